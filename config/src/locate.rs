//! Where a dotted key path is set in a TOML text: the line a validation error points at.
//!
//! A small line scanner, not a TOML parser: the text has already parsed, so each line is a table
//! header (`[a.b]`, `[[a]]`), a `key = value` line (bare, quoted or dotted keys) or something the
//! scanner can skip (comments, blank lines, the continuation of a multi-line value).

/// The 1-based line where `key` (e.g. `lidar.backoff-max-s`) is set, or, when the key itself is
/// not in the text (its default broke a rule together with another key), the line of the nearest
/// table or key above it in the path. `None` when no part of the path is in the text.
pub fn line_of(text: &str, key: &str) -> Option<usize> {
    let mut table: Vec<String> = Vec::new();
    let mut best: Option<(usize, usize)> = None; // (segments matched, line)
    let want: Vec<&str> = key.split('.').collect();
    let consider = |path: &[String], line: usize, best: &mut Option<(usize, usize)>| {
        let matched = path
            .iter()
            .zip(&want)
            .take_while(|(a, b)| a.as_str() == **b)
            .count();
        // Only a path that is a prefix of the key (or the key itself) counts.
        if matched == path.len() && matched > best.map_or(0, |b| b.0) {
            *best = Some((matched, line));
        }
    };
    let mut in_multiline: Option<&str> = None;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        if let Some(close) = in_multiline {
            if raw.contains(close) {
                in_multiline = None;
            }
            continue;
        }
        let t = raw.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        if let Some(inner) = t
            .strip_prefix("[[")
            .and_then(|r| r.split("]]").next())
            .or_else(|| t.strip_prefix('[').and_then(|r| r.split(']').next()))
        {
            table = split_key(inner);
            consider(&table, line, &mut best);
            continue;
        }
        let Some((k, value)) = t.split_once('=') else {
            continue;
        };
        let mut path = table.clone();
        path.extend(split_key(k));
        consider(&path, line, &mut best);
        for close in ["\"\"\"", "'''"] {
            let v = value.trim_start();
            if v.starts_with(close) && !v[3..].contains(close) {
                in_multiline = Some(close);
            }
        }
    }
    best.map(|b| b.1)
}

/// `a."b.c".d` → `["a", "b.c", "d"]`.
fn split_key(k: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quote: Option<char> = None;
    for c in k.trim().chars() {
        match (quote, c) {
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            (None, '.') => out.push(std::mem::take(&mut cur).trim().to_owned()),
            (_, c) => cur.push(c),
        }
    }
    out.push(cur.trim().to_owned());
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "# a comment\n[lidar]\naddress = \"x\"\n  backoff-max-s = 0.1 # trailing\n\n[scorer.ranking.weights]\nD = 0\n[scorer]\ncloud.voxel-m = 9\nnote = \"\"\"\n[not-a-table]\n\"\"\"\n\"quoted-key\" = 1\n";

    #[test]
    fn keys_tables_dotted_and_quoted_keys_are_found() {
        assert_eq!(line_of(TEXT, "lidar.address"), Some(3));
        assert_eq!(line_of(TEXT, "lidar.backoff-max-s"), Some(4));
        assert_eq!(line_of(TEXT, "scorer.ranking.weights.D"), Some(7));
        assert_eq!(line_of(TEXT, "scorer.cloud.voxel-m"), Some(9));
        assert_eq!(line_of(TEXT, "scorer.quoted-key"), Some(13));
    }

    #[test]
    fn a_key_not_in_the_text_points_at_its_nearest_table() {
        assert_eq!(line_of(TEXT, "lidar.watchdog-scan-periods"), Some(2));
        assert_eq!(line_of(TEXT, "scorer.ranking.weights.B"), Some(6));
        assert_eq!(line_of(TEXT, "scorer.top-k"), Some(8));
        assert_eq!(line_of(TEXT, "tilt.source"), None);
        // Inside a multi-line string nothing is a table.
        assert_eq!(line_of(TEXT, "not-a-table"), None);
    }
}
