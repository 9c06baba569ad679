//! The part of a model's text that a diagnostic shows when a line it points into is long:
//! only the lines around its labels, each cut to a window around what the labels point at,
//! with the line and column numbers of the whole text. miette cannot draw a label past
//! column 65,535, and a line of megabytes would help nobody.

use super::ast::Span;
use miette::{MietteError, MietteSpanContents, SourceCode, SourceSpan, SpanContents};

/// The most bytes of one line a diagnostic shows.
pub const SHOWN_LINE: usize = 160;
/// Marks a line cut short at either end.
const CUT: &str = "…";
/// A label over more lines than this is shown on its first line only.
const LABEL_LINES: usize = 8;

/// One line of the source as the excerpt shows it.
#[derive(Debug, Clone)]
struct Kept {
    /// Its line number in the source (0-based).
    line: usize,
    /// The source bytes shown: `from..to`, within the line.
    from: usize,
    to: usize,
    /// The byte column of `from` in its line.
    column: usize,
    /// Where the shown bytes start in the excerpt's text (after a `…` if the line is cut
    /// before them).
    at: usize,
    /// Where the line starts and ends in the excerpt's text, its cut marks included.
    start: usize,
    end: usize,
}

/// The excerpt: kept lines joined by newlines, and how to find source offsets in it.
#[derive(Debug)]
pub struct Excerpt {
    name: String,
    text: String,
    kept: Vec<Kept>,
}

/// A source line a diagnostic shows: its number (0-based), start and end (before its
/// newline), and the parts of the labels on it.
struct Line {
    number: usize,
    start: usize,
    end: usize,
    parts: Vec<(usize, usize)>,
}

/// The line around byte `pos`: its number (0-based), start and end (before the newline).
fn line_around(source: &str, pos: usize) -> (usize, usize, usize) {
    let start = source[..pos].rfind('\n').map_or(0, |i| i + 1);
    let end = source[pos..].find('\n').map_or(source.len(), |i| pos + i);
    let number = source.as_bytes()[..start]
        .iter()
        .filter(|&&b| b == b'\n')
        .count();
    (number, start, end)
}

fn floor_boundary(s: &str, mut i: usize) -> usize {
    i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn ceil_boundary(s: &str, mut i: usize) -> usize {
    i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i += 1;
    }
    i
}

/// The lines that `spans` point into (a long span's first [`LABEL_LINES`]) and the lines
/// next to them, in order.
fn shown_lines(source: &str, spans: &[Span]) -> Vec<Line> {
    let mut lines: Vec<Line> = Vec::new();
    let mut add =
        |(number, start, end): (usize, usize, usize), part: Option<(usize, usize)>| match lines
            .iter_mut()
            .find(|l| l.number == number)
        {
            Some(l) => l.parts.extend(part),
            None => lines.push(Line {
                number,
                start,
                end,
                parts: part.into_iter().collect(),
            }),
        };
    for s in spans {
        let pos = s.start.min(source.len());
        let first = line_around(source, pos);
        add(first, Some((pos, s.end.clamp(pos, first.2))));
        let mut last = first;
        for _ in 1..LABEL_LINES {
            if s.end <= last.2 + 1 || last.2 >= source.len() {
                break;
            }
            last = line_around(source, last.2 + 1);
            add(last, Some((last.1, s.end.clamp(last.1, last.2))));
        }
        if first.1 > 0 {
            add(line_around(source, first.1 - 1), None);
        }
        if last.2 < source.len() {
            add(line_around(source, last.2 + 1), None);
        }
    }
    lines.sort_by_key(|l| l.number);
    lines
}

/// Whether every line a diagnostic with these spans shows is short enough to show whole.
pub fn fits(source: &str, spans: &[Span]) -> bool {
    shown_lines(source, spans)
        .iter()
        .all(|l| l.end - l.start <= SHOWN_LINE)
}

impl Excerpt {
    /// The lines that `spans` point into and the lines next to them, each cut to at most
    /// [`SHOWN_LINE`] bytes around the spans on it.
    pub fn new(name: &str, source: &str, spans: &[Span]) -> Excerpt {
        let mut text = String::new();
        let mut kept = Vec::new();
        for l in shown_lines(source, spans) {
            let lo = l.parts.iter().map(|p| p.0).min().unwrap_or(l.start);
            let (from, to) = if l.end - l.start <= SHOWN_LINE {
                (l.start, l.end)
            } else {
                // Some context before the first label, then as much as fits.
                let from = floor_boundary(source, lo.saturating_sub(SHOWN_LINE / 4).max(l.start));
                (from, ceil_boundary(source, (from + SHOWN_LINE).min(l.end)))
            };
            if !kept.is_empty() {
                text.push('\n');
            }
            let start = text.len();
            if from > l.start {
                text.push_str(CUT);
            }
            let at = text.len();
            text.push_str(&source[from..to]);
            if to < l.end {
                text.push_str(CUT);
            }
            kept.push(Kept {
                line: l.number,
                from,
                to,
                column: from - l.start,
                at,
                start,
                end: text.len(),
            });
        }
        Excerpt {
            name: name.to_string(),
            text,
            kept,
        }
    }

    /// Where source byte `pos` is shown in the excerpt (the nearest shown byte if it is cut).
    fn place(&self, pos: usize) -> usize {
        let k = self
            .kept
            .iter()
            .rev()
            .find(|k| k.from <= pos)
            .unwrap_or(&self.kept[0]);
        k.at + pos.clamp(k.from, k.to) - k.from
    }

    /// A source span as the excerpt shows it: (offset, length).
    pub fn span(&self, s: Span) -> (usize, usize) {
        if self.kept.is_empty() {
            return (0, 0);
        }
        let start = self.place(s.start);
        let end = self.place(s.end).max(start);
        (start, end - start)
    }

    /// The index of the kept line that shows excerpt offset `at`.
    fn kept_at(&self, at: usize) -> usize {
        self.kept.iter().rposition(|k| k.start <= at).unwrap_or(0)
    }
}

impl SourceCode for Excerpt {
    fn read_span<'a>(
        &'a self,
        span: &SourceSpan,
        before: usize,
        after: usize,
    ) -> Result<Box<dyn SpanContents<'a> + 'a>, MietteError> {
        if self.kept.is_empty() || span.offset() > self.text.len() {
            return Err(MietteError::OutOfBounds);
        }
        let mut first = self.kept_at(span.offset());
        let mut last = self.kept_at(span.offset() + span.len()).max(first);
        // Context lines only where the source's lines are next to each other.
        for _ in 0..before {
            if first > 0 && self.kept[first - 1].line + 1 == self.kept[first].line {
                first -= 1;
            }
        }
        for _ in 0..after {
            if last + 1 < self.kept.len() && self.kept[last].line + 1 == self.kept[last + 1].line {
                last += 1;
            }
        }
        let end = self.kept[last].end;
        let (start, column) = if before == 0 {
            // The place itself, with its column in the source.
            let k = &self.kept[first];
            let at = span.offset().clamp(k.at, k.at + (k.to - k.from));
            (at, k.column + at - k.at)
        } else {
            (self.kept[first].start, 0)
        };
        let end = end.max(start);
        Ok(Box::new(MietteSpanContents::new_named(
            self.name.clone(),
            &self.text.as_bytes()[start..end],
            (start, end - start).into(),
            self.kept[first].line,
            column,
            self.kept[last].line - self.kept[first].line + 1,
        )))
    }
}
