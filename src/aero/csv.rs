//! The comma-separated layout the section tables share: an optional UTF-8
//! byte-order mark, `#` comment lines, blank lines, one header line, then
//! data rows of exactly the header's number of fields. One reader, so that
//! every table reports a bad line the same way (table name, line number,
//! the problem).

use super::AeroError;

/// The data rows of a table: each with its 1-based line number and its
/// fields (trimmed; possibly empty).
pub(crate) type Rows<'a> = Vec<(usize, Vec<&'a str>)>;

/// Read `text` (the table `name`) against `header`: comments go to
/// `comment` (line number and the text after `#`, trimmed), which may
/// reject them; the first other non-blank line must be the header; every
/// later one must have `header.len()` fields. Returns the data rows and the
/// number of the last line read (for errors at the end of the text).
pub(crate) fn read<'a>(
    name: &str,
    text: &'a str,
    header: &[&str],
    mut comment: impl FnMut(usize, &'a str) -> Result<(), AeroError>,
) -> Result<(Rows<'a>, usize), AeroError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut header_seen = false;
    let mut rows = Vec::new();
    let mut last_line = 0;
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        last_line = line;
        let s = raw.trim();
        if s.is_empty() {
            continue;
        }
        if let Some(c) = s.strip_prefix('#') {
            comment(line, c.trim())?;
            continue;
        }
        let fields: Vec<&str> = s.split(',').map(str::trim).collect();
        if !header_seen {
            if fields != header {
                return Err(error(
                    name,
                    line,
                    format!("expected the header `{}`, found `{s}`", header.join(",")),
                ));
            }
            header_seen = true;
            continue;
        }
        if fields.len() != header.len() {
            return Err(error(
                name,
                line,
                format!(
                    "expected {} comma-separated fields, found {}",
                    header.len(),
                    fields.len()
                ),
            ));
        }
        rows.push((line, fields));
    }
    if !header_seen {
        let empty = if last_line == 0 { " (empty text)" } else { "" };
        return Err(error(
            name,
            last_line.max(1),
            format!("no header `{}`{empty}", header.join(",")),
        ));
    }
    Ok((rows, last_line))
}

/// A problem at a line of the table `name`.
pub(crate) fn error(name: &str, line: usize, problem: String) -> AeroError {
    AeroError::Csv {
        table: name.to_string(),
        line,
        problem,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn problem(e: AeroError) -> (usize, String) {
        match e {
            AeroError::Csv { line, problem, .. } => (line, problem),
            other => (0, other.to_string()),
        }
    }

    #[test]
    fn rows_comments_and_errors_name_their_line() {
        let text = "\u{feff}# a: 1\n\nx, y\n1,2\n# b\n3, \n";
        let mut seen = Vec::new();
        let (rows, last) = read("t", text, &["x", "y"], |l, c| {
            seen.push((l, c));
            Ok(())
        })
        .unwrap_or_default();
        assert_eq!(seen, vec![(1, "a: 1"), (5, "b")]);
        assert_eq!(rows, vec![(4, vec!["1", "2"]), (6, vec!["3", ""])]);
        assert_eq!(last, 6);
        let bad = |text: &str| {
            read("t", text, &["x", "y"], |_, _| Ok(()))
                .err()
                .map(problem)
        };
        assert_eq!(
            bad("x,z\n"),
            Some((1, "expected the header `x,y`, found `x,z`".into()))
        );
        assert_eq!(
            bad("x,y\n1,2,3\n"),
            Some((2, "expected 2 comma-separated fields, found 3".into()))
        );
        assert_eq!(bad(""), Some((1, "no header `x,y` (empty text)".into())));
        assert_eq!(bad("# only\n"), Some((1, "no header `x,y`".into())));
    }
}
