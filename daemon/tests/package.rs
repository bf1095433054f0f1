//! The .deb (`packaging/build-deb.sh`, cargo-deb). Its description in `daemon/Cargo.toml` is checked
//! always: every file it ships exists, every binary is one the workspace builds, the configuration
//! is a conffile. A built package (`PILEPOSE_DEB=target/debian/pilepose_….deb`) is checked as
//! dpkg sees it: `dpkg-deb -c` and `-I`, and `systemd-analyze verify` on the unit inside it.

use std::path::{Path, PathBuf};
use std::process::Command;

fn crate_dir() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn deb_metadata() -> toml::Table {
    let text = std::fs::read_to_string(crate_dir().join("Cargo.toml")).unwrap();
    let manifest: toml::Table = text.parse().unwrap();
    manifest["package"]["metadata"]["deb"]
        .as_table()
        .expect("[package.metadata.deb]")
        .clone()
}

/// (source, destination) of every asset.
fn assets(deb: &toml::Table) -> Vec<(String, String)> {
    deb["assets"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| {
            let a = a.as_array().unwrap();
            (
                a[0].as_str().unwrap().to_owned(),
                a[1].as_str().unwrap().to_owned(),
            )
        })
        .collect()
}

/// Every `[[bin]]` name the workspace's packages declare.
fn workspace_bins() -> Vec<String> {
    let root = crate_dir().parent().unwrap();
    let mut bins = Vec::new();
    for member in ["daemon", "tools", "tools/view", "tools/bridge"] {
        let text = std::fs::read_to_string(root.join(member).join("Cargo.toml")).unwrap();
        let manifest: toml::Table = text.parse().unwrap();
        for b in manifest["bin"].as_array().unwrap() {
            bins.push(b["name"].as_str().unwrap().to_owned());
        }
    }
    bins
}

#[test]
fn the_package_ships_files_that_exist_and_every_binary_the_workspace_builds() {
    let deb = deb_metadata();
    assert_eq!(deb["name"].as_str(), Some("pilepose"));
    let assets = assets(&deb);
    let bins = workspace_bins();
    let mut shipped = Vec::new();
    for (src, dst) in &assets {
        if let Some(bin) = src.strip_prefix("target/release/") {
            assert!(
                bins.contains(&bin.to_owned()),
                "{bin} is no [[bin]] of the workspace"
            );
            assert_eq!(dst, "usr/bin/");
            shipped.push(bin.to_owned());
        } else {
            assert!(crate_dir().join(src).is_file(), "{src} is not there");
        }
    }
    shipped.sort();
    let mut all = bins.clone();
    all.sort();
    assert_eq!(shipped, all, "every binary goes in the package");
    // The unit itself comes in through systemd-units, from systemd/.
    let units = deb["systemd-units"].as_table().unwrap();
    assert_eq!(units["unit-name"].as_str(), Some("pileposed"));
    let dir = units["unit-scripts"].as_str().unwrap();
    assert!(crate_dir().join(dir).join("pileposed.service").is_file());
    assert!(crate_dir().join(dir).join("pilepose.sysusers").is_file());
    for dst in [
        "usr/lib/tmpfiles.d/pilepose.conf",
        "etc/pilepose/pileposed.toml",
    ] {
        assert!(
            assets.iter().any(|(_, d)| d == dst),
            "nothing installed at /{dst}"
        );
    }
    let conf: Vec<&str> = deb["conf-files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(conf, ["/etc/pilepose/pileposed.toml"]);
    // The unit reads the conffile, as the user and with the directories the entries make.
    let unit = std::fs::read_to_string(crate_dir().join("systemd/pileposed.service")).unwrap();
    assert!(unit.contains("--config /etc/pilepose/pileposed.toml"));
    let sysusers = std::fs::read_to_string(crate_dir().join("systemd/pilepose.sysusers")).unwrap();
    assert!(sysusers.lines().any(|l| l.starts_with("u pilepose ")));
    let tmpfiles =
        std::fs::read_to_string(crate_dir().join("systemd/pilepose.tmpfiles.conf")).unwrap();
    for line in tmpfiles
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
    {
        let fields: Vec<&str> = line.split_whitespace().collect();
        assert!(
            matches!(fields[0], "d" | "x") && fields[1].starts_with('/'),
            "tmpfiles.d line {line:?}"
        );
    }
    assert!(
        tmpfiles.contains("x /tmp/iceoryx2"),
        "iceoryx2's files are never aged out"
    );
}

fn built_deb() -> Option<PathBuf> {
    match std::env::var_os("PILEPOSE_DEB") {
        Some(p) => Some(PathBuf::from(p)),
        None => {
            pilepose_tests::skip_note(
                "PILEPOSE_DEB is not set (packaging/build-deb.sh builds one; PILEPOSE_DEB=its path)",
            );
            None
        }
    }
}

#[test]
fn a_built_package_holds_what_it_should_and_its_unit_verifies() {
    let Some(deb) = built_deb() else {
        return;
    };
    let run = |args: &[&str]| {
        let out = Command::new("dpkg-deb")
            .args(args)
            .arg(&deb)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let contents = run(&["-c"]);
    for bin in workspace_bins() {
        assert!(
            contents.contains(&format!("./usr/bin/{bin}\n")),
            "{bin} missing:\n{contents}"
        );
    }
    for path in [
        "./usr/lib/systemd/system/pileposed.service",
        "./usr/lib/sysusers.d/pilepose.conf",
        "./usr/lib/tmpfiles.d/pilepose.conf",
        "./etc/pilepose/pileposed.toml",
        "./usr/share/doc/pilepose/troubleshooting.md",
    ] {
        assert!(contents.contains(path), "{path} missing:\n{contents}");
    }
    let info = run(&["-I"]);
    assert!(info.contains("Package: pilepose"), "{info}");
    assert!(
        info.contains("Depends:") && info.contains("systemd"),
        "{info}"
    );
    assert!(info.contains("conffiles"), "{info}");

    // Unpacked into a root of its own, the unit verifies against the binaries it ships.
    let root = std::env::temp_dir().join(format!("pilepose-deb-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let out = Command::new("dpkg-deb")
        .arg("-x")
        .arg(&deb)
        .arg(&root)
        .output()
        .unwrap();
    assert!(out.status.success());
    let unit = root.join("usr/lib/systemd/system/pileposed.service");
    let text = std::fs::read_to_string(&unit).unwrap();
    // The packaged daemon has no simulator.
    let help = Command::new(root.join("usr/bin/pileposed"))
        .arg("run")
        .arg("--sim")
        .output()
        .unwrap();
    assert_eq!(
        help.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&help.stderr)
    );
    let local = root.join("pileposed.service");
    std::fs::write(
        &local,
        text.replace(
            "/usr/bin/pileposed",
            root.join("usr/bin/pileposed").to_str().unwrap(),
        ),
    )
    .unwrap();
    let out = Command::new("systemd-analyze")
        .arg("verify")
        .arg(&local)
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&root);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
