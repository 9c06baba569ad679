//! The XML layer of the file readers: `roxmltree` parses (well-formedness, entities,
//! namespaces, no DTD), this module words its errors the way the readers report them
//! (`line N: ...`, naming the tag at fault) and gives the readers a small element view.
//!
//! Errors are plain strings; each reader wraps them with the file's path.

use std::borrow::Cow;

use roxmltree::{Document, Error as XmlError, Node, TextPos};

/// Parses `text`, or says what is wrong with it and where.
pub(crate) fn parse(text: &str) -> Result<Document<'_>, String> {
    Document::parse(text).map_err(|e| describe(text, &e))
}

/// An element of a parsed document; its children are its child elements (comments and
/// processing instructions are skipped).
#[derive(Clone, Copy)]
pub(crate) struct Element<'a, 'i>(Node<'a, 'i>);

impl<'a, 'i: 'a> Element<'a, 'i> {
    pub(crate) fn root(doc: &'a Document<'i>) -> Self {
        Element(doc.root_element())
    }

    pub(crate) fn name(&self) -> &'i str {
        self.0.tag_name().name()
    }

    pub(crate) fn attr(&self, key: &str) -> Option<&'a str> {
        self.0.attribute(key)
    }

    pub(crate) fn children(&self) -> impl Iterator<Item = Element<'a, 'i>> + use<'a, 'i> {
        self.0.children().filter(Node::is_element).map(Element)
    }

    pub(crate) fn children_named<'s>(
        &self,
        name: &'s str,
    ) -> impl Iterator<Item = Element<'a, 'i>> + use<'a, 'i, 's> {
        self.children().filter(move |c| c.name() == name)
    }

    pub(crate) fn child(&self, name: &str) -> Option<Element<'a, 'i>> {
        self.children_named(name).next()
    }

    pub(crate) fn only_child(&self, name: &str) -> Result<Element<'a, 'i>, String> {
        let mut it = self.children_named(name);
        match (it.next(), it.next()) {
            (Some(c), None) => Ok(c),
            (None, _) => Err(format!("<{}> has no <{name}>", self.name())),
            (Some(_), Some(_)) => Err(format!(
                "<{}> has several <{name}> elements; only one is supported",
                self.name()
            )),
        }
    }

    pub(crate) fn count_attr(&self, key: &str) -> Result<usize, String> {
        let v = self
            .attr(key)
            .ok_or_else(|| format!("<{}> has no {key}", self.name()))?;
        v.trim()
            .parse()
            .map_err(|_| format!("{key}=\"{v}\" is not a count"))
    }

    /// The element's own text (entities replaced), joined across comments and children;
    /// borrowed from the file when it is one piece.
    pub(crate) fn text(&self) -> Cow<'a, str> {
        let mut parts = self
            .0
            .children()
            .filter(Node::is_text)
            .filter_map(|n| n.text());
        let Some(first) = parts.next() else {
            return Cow::Borrowed("");
        };
        match parts.next() {
            None => Cow::Borrowed(first),
            Some(second) => {
                let mut all = String::from(first);
                all.push_str(second);
                parts.for_each(|p| all.push_str(p));
                Cow::Owned(all)
            }
        }
    }
}

/// What is wrong with `text`, in the readers' words: `line N: ...` where the parser gives a
/// position, with the tag it falls in where that helps.
fn describe(text: &str, e: &XmlError) -> String {
    let pos = e.pos();
    let at = offset_of(text, pos);
    let line = |msg: &str| format!("line {}: {msg}", pos.row);
    let tag = || tag_before(text, at).unwrap_or("?");
    let found = || text[at..].chars().next().unwrap_or(' ');
    match e {
        XmlError::NoRootNode | XmlError::UnclosedRootNode | XmlError::UnexpectedEndOfStream => {
            cut_short(text, e)
        }
        XmlError::UnexpectedCloseTag(open, close, _) => {
            line(&format!("</{close}> closes <{open}>"))
        }
        XmlError::UnknownToken(_) => {
            let rest = &text[at..];
            if let Some(close) = rest.strip_prefix("</") {
                line(&format!("</{}> closes nothing", name_at(close)))
            } else if let Some(open) = rest.strip_prefix('<') {
                match name_at(open) {
                    "" => line("a '<' that starts no tag"),
                    name => line(&format!("a second root element <{name}>")),
                }
            } else {
                line("text outside the root element")
            }
        }
        XmlError::InvalidName(_) => {
            let before = &text[..at];
            if before.ends_with("</") {
                line("a '</' that names no element")
            } else if before.ends_with('<') {
                match text[at..].strip_prefix('/') {
                    Some(close) => line(&format!("</{}> closes nothing", name_at(close))),
                    None => line("a '<' that starts no tag"),
                }
            } else {
                line(&format!("unexpected {:?} in the tag <{}>", found(), tag()))
            }
        }
        XmlError::InvalidChar(b'=', _, _) => match word_before(&text[..at]) {
            "" => line(&format!("unexpected {:?} in the tag <{}>", found(), tag())),
            key => line(&format!("the attribute {key} of <{}> has no value", tag())),
        },
        XmlError::InvalidChar(quote @ (b'"' | b'\''), b'<', _) => {
            let opened = text[..at].rfind(*quote as char).unwrap_or(0);
            let key = word_before(text[..opened].trim_end().trim_end_matches('='));
            line(&format!("the value of {key} in <{}> holds a '<'", tag()))
        }
        XmlError::InvalidChar2("a quote", _, _) => {
            let key = word_before(text[..at].trim_end().trim_end_matches('='));
            line(&format!("the value of {key} in <{}> is not quoted", tag()))
        }
        XmlError::InvalidChar(expected, _, _) => line(&format!(
            "unexpected {:?} in the tag <{}> (expected {:?})",
            found(),
            tag(),
            *expected as char
        )),
        XmlError::InvalidChar2(expected, _, _) => line(&format!(
            "unexpected {:?} in the tag <{}> (expected {expected})",
            found(),
            tag()
        )),
        XmlError::InvalidAttributeValue(_) => {
            line(&format!("an attribute value in <{}> holds a '<'", tag()))
        }
        XmlError::DuplicatedAttribute(key, _) => {
            line(&format!("<{}> has the attribute {key} twice", tag()))
        }
        XmlError::UnknownEntityReference(name, _) => line(&format!("unknown entity &{name};")),
        XmlError::MalformedEntityReference(_) => line("an '&' without ';'"),
        XmlError::InvalidString("-->", _) => line("unterminated comment"),
        XmlError::InvalidString("?>", _) => line("unterminated <? ... ?>"),
        XmlError::InvalidString(expected, _) => line(&format!("expected {expected:?}")),
        XmlError::NonXmlChar(c, _) => line(&format!(
            "the character U+{:04X} is not allowed in XML",
            u32::from(*c)
        )),
        XmlError::UnknownNamespace(prefix, _) => {
            line(&format!("the namespace prefix {prefix:?} is not declared"))
        }
        XmlError::DtdDetected => match text.find("<!DOCTYPE") {
            Some(k) => format!("line {}: a DOCTYPE is not supported", line_of(text, k)),
            None => "a DOCTYPE is not supported".to_string(),
        },
        XmlError::NodesLimitReached | XmlError::AttributesLimitReached => {
            "it holds more elements or attributes than the reader can count (2^32)".to_string()
        }
        // The rest (namespace declarations, ...) in roxmltree's words, which carry their own
        // line:column.
        other => other.to_string(),
    }
}

/// Why a text that ends too early is refused: which tag it ends inside, or which element it
/// leaves open.
fn cut_short(text: &str, e: &XmlError) -> String {
    let last_lt = text.rfind('<');
    let in_tag = last_lt.filter(|&k| !text[k..].contains('>'));
    if let Some(name) = in_tag.and_then(|_| tag_before(text, text.len())) {
        return format!(
            "line {}: the file ends inside the tag <{name}> (is it truncated?)",
            line_of(text, text.len())
        );
    }
    match e {
        XmlError::NoRootNode => "there is no root element (is the file empty?)".to_string(),
        XmlError::UnclosedRootNode => match innermost_open(text) {
            Some(name) => format!("the file ends inside <{name}> (is it truncated?)"),
            None => "the file ends before its root element is closed (is it truncated?)".into(),
        },
        _ => format!(
            "line {}: the file ends inside a tag (is it truncated?)",
            line_of(text, text.len())
        ),
    }
}

/// Line number (from 1) of byte `pos`.
fn line_of(text: &str, pos: usize) -> usize {
    text.as_bytes()[..pos.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// The byte offset of a parser position (line and column in characters, from 1).
fn offset_of(text: &str, pos: TextPos) -> usize {
    let row = pos.row.max(1) as usize;
    let start = match row {
        1 => 0,
        _ => text
            .match_indices('\n')
            .nth(row - 2)
            .map_or(text.len(), |(k, _)| k + 1),
    };
    text[start..]
        .char_indices()
        .nth(pos.col.max(1) as usize - 1)
        .map_or(text.len(), |(k, _)| start + k)
}

/// The markup that the last `<` before `at` opens, as written after the `<`: `Piece`,
/// `/Piece` for a closing tag, `?xml` for the declaration.
fn tag_before(text: &str, at: usize) -> Option<&str> {
    let lt = text[..at].rfind('<')?;
    let rest = &text[lt + 1..at.max(lt + 1)];
    let lead = rest.chars().next().filter(|c| matches!(c, '/' | '?' | '!'));
    let skip = lead.map_or(0, char::len_utf8);
    let name = &rest[..skip + name_at(&rest[skip..]).len()];
    (name.len() > skip).then_some(name)
}

/// The XML name at the start of `s`.
fn name_at(s: &str) -> &str {
    let end = s
        .find(|c: char| c.is_whitespace() || matches!(c, '<' | '>' | '/' | '=' | '"' | '\''))
        .unwrap_or(s.len());
    &s[..end]
}

/// The name that `s` ends with, after any whitespace.
fn word_before(s: &str) -> &str {
    let s = s.trim_end();
    let start = s
        .rfind(|c: char| c.is_whitespace() || matches!(c, '<' | '>' | '/' | '=' | '"' | '\''))
        .map_or(0, |k| k + 1);
    &s[start..]
}

/// The element left open at the end of a cut file. roxmltree does not say which one; a
/// closing tag that matches no element makes it name the innermost.
fn innermost_open(text: &str) -> Option<String> {
    const PROBE: &str = "</_>";
    let mut probe = String::new();
    probe.try_reserve_exact(text.len() + PROBE.len()).ok()?;
    probe.push_str(text);
    probe.push_str(PROBE);
    match Document::parse(&probe) {
        Err(XmlError::UnexpectedCloseTag(open, _, _)) => Some(open),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each malformed text is refused with the words a reader of the file needs.
    #[test]
    fn malformed_xml_is_described() {
        let cases = [
            ("", "there is no root element (is the file empty?)"),
            ("  \n ", "there is no root element"),
            ("<a><b>text", "the file ends inside <b> (is it truncated?)"),
            (
                "<?xml version=\"1.0\"?>\n<VTKFi",
                "line 2: the file ends inside the tag <VTKFi>",
            ),
            ("<a>\n<b x=\"1", "line 2: the file ends inside the tag <b>"),
            ("<a><b", "line 1: the file ends inside the tag <b>"),
            ("<a></a", "line 1: the file ends inside the tag </a>"),
            ("<a>\n</b>", "line 2: </b> closes <a>"),
            ("<a/></b>", "line 1: </b> closes nothing"),
            ("</b>", "line 1: </b> closes nothing"),
            ("<a/><b/>", "line 1: a second root element <b>"),
            ("<a/>x", "line 1: text outside the root element"),
            ("<a>< b</a>", "line 1: a '<' that starts no tag"),
            ("<a></ a>", "line 1: a '</' that names no element"),
            (
                "<a\n x=\"1\"\n<b/></a>",
                "line 3: unexpected '<' in the tag <a>",
            ),
            (
                "<a><b></b\n<c/></a>",
                "line 2: unexpected '<' in the tag </b>",
            ),
            ("<a x=1/>", "line 1: the value of x in <a> is not quoted"),
            ("<a x=\"1<\"/>", "line 1: the value of x in <a> holds a '<'"),
            ("<a x/>", "line 1: the attribute x of <a> has no value"),
            (
                "<a x=\"1\" x=\"2\"/>",
                "line 1: <a> has the attribute x twice",
            ),
            ("<a>&foo;</a>", "line 1: unknown entity &foo;"),
            ("<a>& b</a>", "line 1: an '&' without ';'"),
            ("<a><!-- b", "line 1: unterminated comment"),
            ("\n<!DOCTYPE a><a/>", "line 2: a DOCTYPE is not supported"),
            (
                "<a b:c=\"1\"/>",
                "line 1: the namespace prefix \"b\" is not declared",
            ),
            (
                "<a>\u{1}</a>",
                "line 1: the character U+0001 is not allowed in XML",
            ),
        ];
        for (text, words) in cases {
            let msg = parse(text).map(|_| ()).expect_err(text);
            assert!(
                msg.contains(words),
                "{text:?}: {msg:?} should say {words:?}"
            );
        }
    }

    #[test]
    fn positions_map_back_to_bytes() {
        let text = "ab\nçd\ne";
        assert_eq!(offset_of(text, TextPos::new(1, 1)), 0);
        assert_eq!(offset_of(text, TextPos::new(2, 2)), 5);
        assert_eq!(offset_of(text, TextPos::new(3, 1)), 7);
        assert_eq!(offset_of(text, TextPos::new(9, 9)), text.len());
    }

    #[test]
    fn text_joins_the_pieces_of_an_element() {
        let doc = parse("<a>x<!-- c -->y<b>no</b>z&amp;</a>").unwrap();
        let a = Element::root(&doc);
        assert_eq!(a.text(), "xyz&");
        assert_eq!(a.only_child("b").unwrap().text(), "no");
        assert!(matches!(
            a.only_child("b").unwrap().text(),
            Cow::Borrowed(_)
        ));
        assert_eq!(a.children().count(), 1);
    }
}
