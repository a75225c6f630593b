//! Byte offsets <-> (line, column) positions. Editors count columns in UTF-16 code units
//! (the Language Server Protocol's default, and JavaScript strings in the playground);
//! robc's spans are byte offsets into UTF-8. Lines end at `\n` (a `\r` before it belongs to
//! the line's text, which is what LSP clients expect for `\r\n` files too: they never
//! address a column past the `\r`).

/// The start of every line of a text.
#[derive(Clone, Debug)]
pub struct LineIndex {
    starts: Vec<usize>,
    len: usize,
}

/// A zero-based line and a column in UTF-16 code units.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Position {
    /// The line, from 0.
    pub line: u32,
    /// The column in UTF-16 code units from the line's start, from 0.
    pub column: u32,
}

impl LineIndex {
    /// Indexes the lines of `text`.
    pub fn new(text: &str) -> LineIndex {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        LineIndex {
            starts,
            len: text.len(),
        }
    }

    /// The position of byte `offset` of `text` (the text this index was built from). An
    /// offset inside a character counts from that character's start; past the end, the end.
    pub fn position(&self, text: &str, offset: usize) -> Position {
        let mut offset = offset.min(self.len);
        while !text.is_char_boundary(offset) {
            offset -= 1;
        }
        let line = self.starts.partition_point(|&s| s <= offset) - 1;
        let column: usize = text[self.starts[line]..offset]
            .chars()
            .map(char::len_utf16)
            .sum();
        Position {
            line: line as u32,
            column: column as u32,
        }
    }

    /// The byte offset of a position. A column past the line's end gives the end of the
    /// line (before its `\n`); a line past the last gives the end of the text; a column in
    /// the middle of a surrogate pair gives the character's start.
    pub fn offset(&self, text: &str, pos: Position) -> usize {
        let Some(&start) = self.starts.get(pos.line as usize) else {
            return self.len;
        };
        let end = self
            .starts
            .get(pos.line as usize + 1)
            .map_or(self.len, |&next| next - 1);
        let mut units = 0usize;
        for (i, c) in text[start..end].char_indices() {
            if units + c.len_utf16() > pos.column as usize {
                return start + i;
            }
            units += c.len_utf16();
        }
        end
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utf16_columns_round_trip() {
        // `é` is 2 bytes and 1 unit, `𝛼` 4 bytes and 2 units (a surrogate pair).
        let text = "ab\n// é𝛼 x\r\nlast";
        let ix = LineIndex::new(text);
        let x = text.find('x').unwrap();
        let p = ix.position(text, x);
        assert_eq!(p, Position { line: 1, column: 7 });
        assert_eq!(ix.offset(text, p), x);
        assert_eq!(
            ix.position(text, text.len()),
            Position { line: 2, column: 4 }
        );
        // Inside the surrogate pair: the character's start.
        let alpha = text.find('𝛼').unwrap();
        assert_eq!(ix.offset(text, Position { line: 1, column: 5 }), alpha);
        // Past the line's end: before the newline (after the `\r`).
        assert_eq!(
            ix.offset(
                text,
                Position {
                    line: 1,
                    column: 99
                }
            ),
            text.find('\n').unwrap() + 1 + "// é𝛼 x\r".len()
        );
        assert_eq!(ix.offset(text, Position { line: 9, column: 0 }), text.len());
        // An offset inside a character: that character's start.
        assert_eq!(ix.position(text, alpha + 1), ix.position(text, alpha));
    }
}
