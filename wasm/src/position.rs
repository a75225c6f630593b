//! Byte offsets (what diagnostics carry) to the positions the page needs: the 1-based line
//! and column of `robc::diag::render::line_col` for people, plus UTF-16 offsets for the
//! editor, whose documents are JavaScript strings.

use robc::diag::render::line_col;
use serde::Serialize;

/// One point in the source, in every unit the page uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Position {
    /// Byte offset into the UTF-8 source.
    pub offset: usize,
    /// Offset in UTF-16 code units (CodeMirror's document positions).
    pub utf16: usize,
    /// 1-based line.
    pub line: usize,
    /// 1-based column, counted in Unicode scalar values.
    pub column: usize,
}

/// The position of a byte offset. Offsets past the end are clamped to the end, and offsets
/// inside a multi-byte character to its start, so a slightly wrong span from a stage can
/// never make the page fail.
pub fn position(source: &str, offset: usize) -> Position {
    let mut offset = offset.min(source.len());
    while !source.is_char_boundary(offset) {
        offset -= 1;
    }
    let lc = line_col(source, offset);
    Position {
        offset,
        utf16: source[..offset].encode_utf16().count(),
        line: lc.line,
        column: lc.column,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_and_columns_are_one_based() {
        let src = "ab\ncd\n\nef";
        let lc = |k| (position(src, k).line, position(src, k).column);
        assert_eq!(lc(0), (1, 1));
        assert_eq!(lc(2), (1, 3));
        assert_eq!(lc(3), (2, 1));
        assert_eq!(lc(6), (3, 1));
        assert_eq!(lc(8), (4, 2));
    }

    #[test]
    fn utf16_counts_code_units_not_bytes() {
        // 'δ' is 2 bytes and 1 UTF-16 unit; '𝛼' is 4 bytes and 2 units.
        let p = position("δ𝛼x", 6);
        assert_eq!((p.utf16, p.column), (3, 3));
    }

    #[test]
    fn out_of_range_and_mid_char_offsets_are_clamped() {
        assert_eq!(position("δx", 1).offset, 0);
        assert_eq!(position("δx", 99).offset, 3);
    }

    proptest::proptest! {
        #[test]
        fn position_agrees_with_a_naive_scan(s in "[a-zδ𝛼\n ]{0,40}", k in 0usize..200) {
            let p = position(&s, k);
            let before = &s[..p.offset];
            proptest::prop_assert_eq!(p.line, before.matches('\n').count() + 1);
            let last_line = before.rsplit('\n').next().unwrap_or("");
            proptest::prop_assert_eq!(p.column, last_line.chars().count() + 1);
            proptest::prop_assert_eq!(p.utf16, before.encode_utf16().count());
        }
    }
}
