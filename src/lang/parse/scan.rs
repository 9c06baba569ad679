//! Scanning the source text apart from the parser: brackets outside comments and strings,
//! and line numbers.

/// Calls `f(i, byte)` for each bracket and each newline of `source[from..to]` that is not in a
/// comment or a string (a string ends on its line; an unterminated one is just a quote).
pub(super) fn scan(source: &str, from: usize, to: usize, mut f: impl FnMut(usize, u8)) {
    let b = source.as_bytes();
    let to = to.min(b.len());
    let mut i = from;
    while i < to {
        match b[i] {
            b'/' if b.get(i + 1) == Some(&b'/') => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            b'/' if b.get(i + 1) == Some(&b'*') => {
                i += 2;
                while i + 1 < b.len() && !(b[i] == b'*' && b[i + 1] == b'/') {
                    i += 1;
                }
                i += 1;
            }
            b'"' => {
                let end = (i + 1..b.len()).find(|&j| b[j] == b'"' || b[j] == b'\n');
                if let Some(j) = end.filter(|&j| b[j] == b'"') {
                    i = j;
                }
            }
            c @ (b'(' | b'{' | b'[' | b')' | b'}' | b']' | b'\n') => f(i, c),
            _ => {}
        }
        i += 1;
    }
}

/// The brackets still open at `pos`, outermost first.
pub(super) fn open_brackets(source: &str, pos: usize) -> Vec<(usize, char)> {
    let mut stack = Vec::new();
    scan(source, 0, pos, |i, c| match c {
        b'(' | b'{' | b'[' => stack.push((i, c as char)),
        b')' | b'}' | b']' => {
            stack.pop();
        }
        _ => {}
    });
    stack
}

pub(super) fn line_of(source: &str, pos: usize) -> usize {
    source[..pos.min(source.len())].matches('\n').count() + 1
}

pub(super) fn closer(open: char) -> char {
    match open {
        '(' => ')',
        '[' => ']',
        _ => '}',
    }
}
