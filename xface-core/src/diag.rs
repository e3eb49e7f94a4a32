//! Located diagnostics: every reader reports `file:line:column: expected …, found …`.

use std::fmt;

/// A place in a text file. Lines and columns count from 1; columns count characters.
#[derive(Clone, PartialEq, Eq, Debug)]
pub struct Location {
    /// The file as the user named it (or a label such as `<stdin>`).
    pub file: String,
    /// Line, from 1.
    pub line: usize,
    /// Column, from 1, in characters.
    pub column: usize,
}

impl Location {
    /// A location in `file`.
    pub(crate) fn new(file: impl Into<String>, line: usize, column: usize) -> Location {
        Location {
            file: file.into(),
            line,
            column,
        }
    }

    /// The location of a byte offset in `text`.
    pub fn of_offset(file: impl Into<String>, text: &str, offset: usize) -> Location {
        let (line, column) = line_column(text, offset);
        Location::new(file, line, column)
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.file, self.line, self.column)
    }
}

/// 1-based line and character column of a byte offset in `text` (clamped to its end).
pub(crate) fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[line_start..].chars().count() + 1)
}

/// A whitespace-separated word of a line, with where it starts.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(crate) struct Word<'a> {
    /// The text.
    pub text: &'a str,
    /// Byte offset in the line.
    pub offset: usize,
    /// Column in the line, from 1, in characters.
    pub column: usize,
}

impl Word<'_> {
    /// The column just after the word.
    pub(crate) fn end_column(&self) -> usize {
        self.column + self.text.chars().count()
    }
}

/// The whitespace-separated words of a line, with their columns.
pub(crate) fn words(line: &str) -> impl Iterator<Item = Word<'_>> {
    let mut column = 1;
    let mut start: Option<(usize, usize)> = None;
    let mut chars = line
        .char_indices()
        .chain(std::iter::once((line.len(), ' ')));
    std::iter::from_fn(move || {
        for (offset, ch) in chars.by_ref() {
            let word = if ch.is_whitespace() {
                start.take().map(|(s, c)| Word {
                    text: &line[s..offset],
                    offset: s,
                    column: c,
                })
            } else {
                start.get_or_insert((offset, column));
                None
            };
            column += 1;
            if word.is_some() {
                return word;
            }
        }
        None
    })
}

/// A file that does not say what it should at some place.
#[derive(Clone, PartialEq, Eq, Debug, thiserror::Error)]
#[error("{location}: expected {expected}, found {found}")]
pub struct SyntaxError {
    /// Where.
    pub location: Location,
    /// What the format requires there.
    pub expected: String,
    /// What the file has there.
    pub found: String,
}

impl SyntaxError {
    /// An error at `location`.
    pub(crate) fn new(
        location: Location,
        expected: impl Into<String>,
        found: impl Into<String>,
    ) -> Self {
        SyntaxError {
            location,
            expected: expected.into(),
            found: found.into(),
        }
    }
}

/// How to show a token in "found …": quoted, shortened when long.
pub(crate) fn quoted(token: &str) -> String {
    const MAX: usize = 40;
    if token.chars().count() > MAX {
        let short: String = token.chars().take(MAX).collect();
        format!("`{short}…`")
    } else {
        format!("`{token}`")
    }
}

/// Fails at the first element nested deeper than [`crate::limits::MAX_NESTING`], so the
/// readers that walk an XML tree recursively never run out of stack.
pub(crate) fn check_xml_depth(
    document: &roxmltree::Document<'_>,
    file: &str,
    text: &str,
) -> Result<(), SyntaxError> {
    // Document order visits a parent before its children: each depth is its parent's + 1.
    let mut depths = vec![0usize; document.descendants().count()];
    for node in document.descendants() {
        let depth = node.parent().map_or(0, |p| {
            depths.get(p.id().get_usize()).copied().unwrap_or(0) + 1
        });
        if let Some(slot) = depths.get_mut(node.id().get_usize()) {
            *slot = depth;
        }
        if node.is_element() && depth > crate::limits::MAX_NESTING {
            return Err(SyntaxError::new(
                Location::of_offset(file, text, node.range().start),
                format!(
                    "elements nested at most {} deep (limits::MAX_NESTING)",
                    crate::limits::MAX_NESTING
                ),
                format!("<{}> at depth {depth}", node.tag_name().name()),
            ));
        }
    }
    Ok(())
}

/// The candidate most similar to `name`, if similar enough to be what was meant.
pub fn nearest<'n>(name: &str, candidates: &[&'n str]) -> Option<&'n str> {
    candidates
        .iter()
        .map(|c| {
            (
                strsim::jaro_winkler(&name.to_lowercase(), &c.to_lowercase()),
                *c,
            )
        })
        .filter(|(score, _)| *score > 0.8)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column_count_characters() {
        let text = "ab\ncé d\n";
        assert_eq!(line_column(text, 0), (1, 1));
        assert_eq!(line_column(text, 3), (2, 1));
        // 'é' is two bytes: the space after it is the third character.
        assert_eq!(line_column(text, 6), (2, 3));
        assert_eq!(line_column(text, 100), (3, 1));
    }

    #[test]
    fn words_know_their_columns() {
        let found: Vec<(usize, &str)> = words(" ab\tcé  d\r\n")
            .map(|w| (w.column, w.text))
            .collect();
        assert_eq!(found, [(2, "ab"), (5, "cé"), (9, "d")]);
        assert_eq!(words("x").next().map(|w| w.end_column()), Some(2));
        assert_eq!(words("   ").count(), 0);
    }

    #[test]
    fn formats_like_a_compiler() {
        let err = SyntaxError::new(Location::new("joy.fap", 3, 17), "a number", quoted("1x"));
        assert_eq!(
            err.to_string(),
            "joy.fap:3:17: expected a number, found `1x`"
        );
        assert_eq!(quoted(&"x".repeat(50)), format!("`{}…`", "x".repeat(40)));
    }
}
