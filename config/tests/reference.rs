//! The example configuration, the schema and the reference agree.

use pilepose_config::reference::{self, ExampleKey};
use std::path::Path;

const EXAMPLE: &str = include_str!("../example.toml");

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap()
}

fn leaf_keys(prefix: &str, t: &toml::Table, out: &mut Vec<(String, String)>) {
    for (k, v) in t {
        match v {
            toml::Value::Table(inner) => {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                leaf_keys(&p, inner, out);
            }
            _ => out.push((prefix.to_owned(), k.clone())),
        }
    }
}

#[test]
fn every_key_of_the_schema_is_in_the_example() {
    let (_, keys) = reference::example_keys(EXAMPLE);
    let defaults = toml::to_string(&pilepose_config::Config::default()).unwrap();
    let mut schema = Vec::new();
    leaf_keys("", &defaults.parse::<toml::Table>().unwrap(), &mut schema);
    assert!(schema.len() > 80, "{} keys", schema.len());
    for (section, key) in &schema {
        assert!(
            keys.iter().any(|k| &k.section == section && &k.key == key),
            "[{section}] {key} has a default but config/example.toml does not show it"
        );
    }
}

#[test]
fn every_key_of_the_example_is_one_the_schema_takes() {
    let (_, keys) = reference::example_keys(EXAMPLE);
    let commented = keys.iter().filter(|k| !k.set).count();
    assert!(commented >= 5, "{commented} optional keys");
    for ExampleKey {
        section,
        key,
        value,
        line,
        ..
    } in &keys
    {
        // Each alone in its section: an unknown key or a wrong type is refused by the schema.
        let text = format!("[{section}]\n{key} = {value}\n");
        if let Err(e) = pilepose_config::parse(&text, "example") {
            panic!("config/example.toml line {line}: [{section}] {key} = {value}: {e}");
        }
    }
    // A misspelt key is refused the same way, so the check above can fail.
    assert!(pilepose_config::parse("[scorer.bucket]\nwidht-m = 2.5\n", "x").is_err());
}

#[test]
fn the_reference_is_written_from_the_example() {
    let path = repo().join(reference::REFERENCE_PATH);
    let committed =
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        committed == reference::markdown(EXAMPLE),
        "{} is not what the example gives: run `{}`",
        path.display(),
        reference::REGENERATE
    );
    assert!(committed.contains("| `width-m` | `2.5` | Bucket width"));
    assert!(committed.contains("| `scan-frequency-hz` | unset (e.g. `50.0`) |"));
}
