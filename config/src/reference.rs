//! The configuration reference (`docs/configuration.md`), written from `config/example.toml`:
//! every section, every key with its default, and the comment that explains it.
//!
//! Why from the example: it is the one file that already says what each key means, beside the
//! value it has by default, and tests keep it in step with the schema both ways (every key the
//! schema has is in it, every key in it, commented-out ones too, is one the schema accepts, and
//! its values are the defaults). The reference is then checked to be what this module writes, so
//! the three cannot drift apart.

use std::fmt::Write;

/// Where the reference lives, and the command that rewrites it.
pub const REFERENCE_PATH: &str = "docs/configuration.md";
/// The command that writes [`REFERENCE_PATH`].
pub const REGENERATE: &str =
    "cargo run -q -p pilepose-config --example reference > docs/configuration.md";

/// A key of the example: its section, name, value as written, whether it is set (or shown
/// commented out: unset by default), and the comment above its group.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ExampleKey {
    /// `scorer.bucket`.
    pub section: String,
    /// `width-m`.
    pub key: String,
    /// `2.5`, as written.
    pub value: String,
    /// False for a key shown commented out (`# key = value`): unset by default.
    pub set: bool,
    /// The comment block above the key's group (shared by the keys under one comment).
    pub doc: String,
    /// 1-based line in the example.
    pub line: usize,
}

/// `key = value` with a bare key and a value that is TOML (a commented line of prose that
/// happens to hold " = " is not a key).
fn key_value(s: &str) -> Option<(&str, &str)> {
    let (k, v) = s.split_once(" = ")?;
    let (k, v) = (k.trim(), v.trim());
    let bare = !k.is_empty()
        && k.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    let value = format!("v = {v}").parse::<toml::Table>().is_ok();
    (bare && value).then_some((k, v))
}

/// Every key of the example, in order, with the file's opening comment.
pub fn example_keys(example: &str) -> (String, Vec<ExampleKey>) {
    let mut intro = String::new();
    let mut section = String::new();
    let mut doc = String::new();
    let mut group_doc = String::new();
    let mut keys = Vec::new();
    for (i, raw) in example.lines().enumerate() {
        let line = raw.trim();
        if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            section = name.to_owned();
            doc.clear();
            group_doc.clear();
            continue;
        }
        if line.is_empty() {
            doc.clear();
            group_doc.clear();
            continue;
        }
        let (set, body) = match line.strip_prefix('#') {
            Some(c) => (false, c.trim()),
            None => (true, line),
        };
        match key_value(body) {
            // A key, set or shown commented out; the comment above is its group's.
            Some((k, v)) if set || !section.is_empty() => {
                if !doc.is_empty() {
                    group_doc = std::mem::take(&mut doc);
                }
                keys.push(ExampleKey {
                    section: section.clone(),
                    key: k.to_owned(),
                    value: v.to_owned(),
                    set,
                    doc: group_doc.clone(),
                    line: i + 1,
                });
            }
            _ if section.is_empty() => {
                intro.push_str(body);
                intro.push('\n');
            }
            _ => {
                if !doc.is_empty() {
                    doc.push(' ');
                }
                doc.push_str(body);
            }
        }
    }
    (intro, keys)
}

/// The reference's text: the example's opening comment, then a table per section: each key,
/// its default, and what it means (the comment above its group, on the group's first key).
pub fn markdown(example: &str) -> String {
    let (intro, keys) = example_keys(example);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# Configuration reference\n\n<!-- Written from config/example.toml by\n    {REGENERATE}\na test fails when it is not. Edit the example, then run that. -->\n"
    );
    for l in intro.lines() {
        let _ = writeln!(out, "{l}  ");
    }
    let mut section = None;
    let mut doc: Option<&str> = None;
    for k in &keys {
        if section != Some(k.section.as_str()) {
            section = Some(k.section.as_str());
            doc = None;
            let _ = writeln!(
                out,
                "\n## `[{}]`\n\n| key | default | meaning |\n|---|---|---|",
                k.section
            );
        }
        let meaning = if doc == Some(k.doc.as_str()) {
            "〃".to_owned()
        } else {
            doc = Some(k.doc.as_str());
            k.doc.replace('|', "\\|")
        };
        let default = if k.set {
            format!("`{}`", k.value)
        } else {
            format!("unset (e.g. `{}`)", k.value)
        };
        let _ = writeln!(out, "| `{}` | {default} | {meaning} |", k.key);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_take_the_comment_above_their_group() {
        let (intro, keys) = example_keys(
            "# A file.\n\n[a]\n# What x and y are.\nx = 1\ny = [2, 3]\n# z, unset.\n# z = \"q\"\n\nw = 4\n",
        );
        assert_eq!(intro, "A file.\n");
        let got: Vec<_> = keys
            .iter()
            .map(|k| (k.key.as_str(), k.set, k.doc.as_str(), k.line))
            .collect();
        assert_eq!(
            got,
            [
                ("x", true, "What x and y are.", 5),
                ("y", true, "What x and y are.", 6),
                ("z", false, "z, unset.", 8),
                ("w", true, "", 10)
            ]
        );
        let md = markdown("[a]\n# Doc.\nx = 1\n# y = 2\n# A \"q\" = here is prose.\nz = 3\n");
        assert!(
            md.contains("## `[a]`\n\n| key | default | meaning |"),
            "{md}"
        );
        assert!(md.contains("| `x` | `1` | Doc. |"), "{md}");
        assert!(md.contains("| `y` | unset (e.g. `2`) | 〃 |"), "{md}");
        assert!(
            md.contains("| `z` | `3` | A \"q\" = here is prose. |"),
            "{md}"
        );
    }
}
