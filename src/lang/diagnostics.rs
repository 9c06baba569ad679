//! Diagnostics: a code, a message, the offending span with a label, and a hint; rendered
//! through miette with the file name, line and column and the source line underlined.

use super::ast::Span;
use super::excerpt::{self, Excerpt};
use miette::{GraphicalReportHandler, GraphicalTheme, LabeledSpan, NamedSource, Severity};
use std::fmt;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    Error,
    Warning,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Label {
    pub span: Span,
    pub text: String,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostic {
    pub level: Level,
    /// Stable identifier, e.g. `pm::unknown-name`.
    pub code: &'static str,
    pub message: String,
    /// The primary label (the caret), if the problem has a place in the model file.
    pub primary: Option<Label>,
    pub secondary: Vec<Label>,
    pub help: Option<String>,
}

impl Diagnostic {
    pub fn error(code: &'static str, message: impl Into<String>) -> Self {
        Diagnostic {
            level: Level::Error,
            code,
            message: message.into(),
            primary: None,
            secondary: Vec::new(),
            help: None,
        }
    }
    pub fn warning(code: &'static str, message: impl Into<String>) -> Self {
        Diagnostic {
            level: Level::Warning,
            ..Diagnostic::error(code, message)
        }
    }
    pub fn at(mut self, span: Span, text: impl Into<String>) -> Self {
        self.primary = Some(Label {
            span,
            text: text.into(),
        });
        self
    }
    pub fn also(mut self, span: Span, text: impl Into<String>) -> Self {
        self.secondary.push(Label {
            span,
            text: text.into(),
        });
        self
    }
    pub fn help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }
    pub fn help_opt(mut self, help: Option<String>) -> Self {
        if help.is_some() {
            self.help = help;
        }
        self
    }
    pub fn is_error(&self) -> bool {
        self.level == Level::Error
    }
}

/// The text a diagnostic is shown in: the whole model, or an excerpt of it when a line it
/// points into is too long to show.
#[derive(Debug)]
enum Shown {
    Whole(NamedSource<String>),
    Excerpt(Excerpt),
}

/// A diagnostic bound to its source, in the shape miette renders.
#[derive(Debug)]
struct Report<'a> {
    diag: &'a Diagnostic,
    source: Shown,
    /// The source's length: labels are clamped to it.
    len: usize,
}

impl fmt::Display for Report<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&clip_quotes(&self.diag.message))
    }
}

impl std::error::Error for Report<'_> {}

impl miette::Diagnostic for Report<'_> {
    fn code<'b>(&'b self) -> Option<Box<dyn fmt::Display + 'b>> {
        Some(Box::new(self.diag.code))
    }
    fn severity(&self) -> Option<Severity> {
        Some(match self.diag.level {
            Level::Error => Severity::Error,
            Level::Warning => Severity::Warning,
        })
    }
    fn help<'b>(&'b self) -> Option<Box<dyn fmt::Display + 'b>> {
        self.diag
            .help
            .as_ref()
            .map(|h| Box::new(clip_quotes(h)) as Box<dyn fmt::Display>)
    }
    fn source_code(&self) -> Option<&dyn miette::SourceCode> {
        self.diag.primary.as_ref()?;
        Some(match &self.source {
            Shown::Whole(s) => s,
            Shown::Excerpt(e) => e,
        })
    }
    fn labels(&self) -> Option<Box<dyn Iterator<Item = LabeledSpan> + '_>> {
        let primary = self.diag.primary.as_ref()?;
        let len = self.len;
        let place = |s: Span| {
            let start = s.start.min(len);
            let s = Span::new(start, s.end.clamp(start, len));
            match &self.source {
                Shown::Whole(_) => (s.start, s.end - s.start),
                Shown::Excerpt(e) => e.span(s),
            }
        };
        let text = |l: &Label| Some(clip_quotes(&l.text)).filter(|t| !t.is_empty());
        let mut labels = vec![LabeledSpan::new_primary_with_span(
            text(primary),
            place(primary.span),
        )];
        for l in &self.diag.secondary {
            labels.push(LabeledSpan::new_with_span(text(l), place(l.span)));
        }
        Some(Box::new(labels.into_iter()))
    }
}

/// The longest text in backticks a message shows whole; a longer one (a name of 70,000
/// characters) is shown by its start and end.
const QUOTED: usize = 60;

/// `text` with every backtick-quoted part longer than [`QUOTED`] characters cut in the middle,
/// and its length said after it.
fn clip_quotes(text: &str) -> String {
    if text.len() <= QUOTED {
        return text.to_string();
    }
    let parts: Vec<&str> = text.split('`').collect();
    let mut out = String::with_capacity(text.len().min(4096));
    let mut note = None;
    for (i, part) in parts.iter().enumerate() {
        if i > 0 {
            out.push('`');
        }
        if let Some(n) = note.take() {
            out.push_str(&format!(" ({n} characters)"));
        }
        let n = part.chars().count();
        // Odd parts are quoted, when a backtick closes them.
        if i % 2 == 1 && i + 1 < parts.len() && n > QUOTED {
            out.extend(part.chars().take(QUOTED / 2));
            out.push('…');
            out.extend(part.chars().skip(n - 10));
            note = Some(n);
        } else {
            out.push_str(part);
        }
    }
    out
}

/// Renders diagnostics as text. Plain (no colour) output is stable and is what snapshot
/// tests compare; colour is for terminals.
pub struct Renderer {
    handler: GraphicalReportHandler,
}

impl Renderer {
    pub fn plain() -> Self {
        Renderer {
            handler: GraphicalReportHandler::new_themed(GraphicalTheme::unicode_nocolor())
                .with_width(100)
                .with_links(false),
        }
    }
    pub fn coloured() -> Self {
        Renderer {
            handler: GraphicalReportHandler::new_themed(GraphicalTheme::unicode())
                .with_width(100)
                .with_links(false),
        }
    }
    pub fn render(&self, diag: &Diagnostic, file: &str, source: &str) -> String {
        let spans: Vec<Span> = diag
            .primary
            .iter()
            .chain(&diag.secondary)
            .map(|l| l.span)
            .collect();
        let shown = if excerpt::fits(source, &spans) {
            Shown::Whole(NamedSource::new(file, source.to_string()))
        } else {
            Shown::Excerpt(Excerpt::new(file, source, &spans))
        };
        let report = Report {
            diag,
            source: shown,
            len: source.len(),
        };
        let mut out = String::new();
        if self.handler.render_report(&mut out, &report).is_err() {
            out = format!("{}: {}\n", file, diag.message);
        }
        out
    }
    pub fn render_all(&self, diags: &[Diagnostic], file: &str, source: &str) -> String {
        diags
            .iter()
            .map(|d| self.render(d, file, source))
            .collect::<Vec<_>>()
            .join("\n")
    }
}

/// The closest of `candidates` to `name`, if it is close enough to be a likely typo.
pub fn did_you_mean<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    let mut best: Option<(&str, f64)> = None;
    for c in candidates {
        if c == name {
            continue;
        }
        let score = strsim::jaro_winkler(name, c);
        let dist = strsim::levenshtein(name, c);
        let close = dist <= 2.max(name.len() / 3) || score > 0.85;
        if close && best.is_none_or(|(_, s)| score > s) {
            best = Some((c, score));
        }
    }
    best.map(|(c, _)| c)
}

/// How many candidates a hint lists at most.
const LISTED: usize = 12;

/// A "did you mean" hint when a candidate is close, however many there are; otherwise the list
/// of what is allowed, or of the 12 closest when there are more.
pub fn suggest(name: &str, candidates: &[&str], what: &str) -> Option<String> {
    if let Some(c) = did_you_mean(name, candidates.iter().copied()) {
        return Some(format!("did you mean `{c}`?"));
    }
    if candidates.is_empty() {
        return None;
    }
    let quoted = |cs: &[&str]| {
        cs.iter()
            .map(|c| format!("`{c}`"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if candidates.len() <= LISTED {
        return Some(format!("{what}: {}", quoted(candidates)));
    }
    let mut ranked: Vec<&str> = candidates.to_vec();
    // Stable: equally close candidates keep their order.
    ranked.sort_by(|a, b| {
        strsim::jaro_winkler(name, b)
            .partial_cmp(&strsim::jaro_winkler(name, a))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    ranked.truncate(LISTED);
    Some(format!(
        "{what} (the {LISTED} closest of {}): {}",
        candidates.len(),
        quoted(&ranked)
    ))
}
