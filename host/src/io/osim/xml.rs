//! A small element tree over `quick-xml` events, with the line of every element, so that model
//! errors can point at the line that caused them. Comments, declarations and processing
//! instructions are dropped; text is kept per element with entities resolved.

use quick_xml::Reader;
use quick_xml::events::{BytesStart, Event};

/// An XML element with its direct text and children.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Element {
    /// Tag name.
    pub name: String,
    /// Attributes in document order, values unescaped.
    pub attrs: Vec<(String, String)>,
    /// The element's own text (not its children's), concatenated.
    pub text: String,
    /// Child elements in document order.
    pub children: Vec<Element>,
    /// 1-based line of the start tag.
    pub line: usize,
}

impl Element {
    /// Value of attribute `key`.
    pub fn attr(&self, key: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// The `name` attribute, or "" when absent.
    pub fn name_attr(&self) -> &str {
        self.attr("name").unwrap_or("")
    }

    /// First child with tag `tag`.
    pub fn child(&self, tag: &str) -> Option<&Element> {
        self.children.iter().find(|c| c.name == tag)
    }

    /// Text, trimmed.
    pub fn trimmed(&self) -> &str {
        self.text.trim()
    }
}

/// A syntax problem at a position (both 1-based).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct XmlError {
    pub line: usize,
    pub column: usize,
    pub message: String,
}

/// Byte offset → (line, column), both 1-based.
struct LineIndex {
    newlines: Vec<usize>,
}

impl LineIndex {
    fn new(text: &str) -> Self {
        let newlines = text
            .bytes()
            .enumerate()
            .filter(|(_, b)| *b == b'\n')
            .map(|(i, _)| i)
            .collect();
        Self { newlines }
    }

    fn locate(&self, offset: usize) -> (usize, usize) {
        let line0 = self.newlines.partition_point(|&n| n < offset);
        let line_start = if line0 == 0 {
            0
        } else {
            self.newlines[line0 - 1] + 1
        };
        (line0 + 1, offset.saturating_sub(line_start) + 1)
    }
}

fn start_element(
    e: &BytesStart<'_>,
    line: usize,
    index: &LineIndex,
    offset: usize,
) -> Result<Element, XmlError> {
    let name = e.name().as_ref().to_string();
    let mut attrs = Vec::new();
    for a in e.attributes() {
        let a = a.map_err(|err| {
            let (line, column) = index.locate(offset);
            XmlError {
                line,
                column,
                message: format!("bad attribute in <{name}>: {err}"),
            }
        })?;
        let value = a
            .normalized_value(quick_xml::XmlVersion::Implicit1_0)
            .map_err(|err| {
                let (line, column) = index.locate(offset);
                XmlError {
                    line,
                    column,
                    message: format!("bad attribute value in <{name}>: {err}"),
                }
            })?;
        attrs.push((a.key.as_ref().to_string(), value.into_owned()));
    }
    Ok(Element {
        name,
        attrs,
        text: String::new(),
        children: Vec::new(),
        line,
    })
}

/// Parses a whole document and returns its root element.
pub(crate) fn parse(text: &str) -> Result<Element, XmlError> {
    let index = LineIndex::new(text);
    let mut reader = Reader::from_str(text);
    // A lone `&` in text is not XML, but OpenSim accepts it and real models have one
    // (lenhart2015's `<publications>`: "Smith, C. R., & Thelen").
    reader.config_mut().allow_dangling_amp = true;
    let mut stack: Vec<Element> = Vec::new();
    let mut root: Option<Element> = None;
    loop {
        let before = reader.buffer_position() as usize;
        let event = match reader.read_event() {
            Ok(e) => e,
            Err(err) => {
                let (line, column) = index.locate(reader.error_position() as usize);
                return Err(XmlError {
                    line,
                    column,
                    message: err.to_string(),
                });
            }
        };
        // The event's markup starts after any whitespace the previous position left.
        let skipped = text
            .get(before..)
            .map_or(0, |rest| rest.len() - rest.trim_start().len());
        let at = before + skipped;
        let (line, _) = index.locate(at);
        match event {
            Event::Start(e) => stack.push(start_element(&e, line, &index, at)?),
            Event::Empty(e) => {
                let el = start_element(&e, line, &index, at)?;
                match stack.last_mut() {
                    Some(parent) => parent.children.push(el),
                    None => {
                        root.get_or_insert(el);
                    }
                }
            }
            Event::End(_) => {
                // quick-xml has already checked that the end tag matches.
                if let Some(el) = stack.pop() {
                    match stack.last_mut() {
                        Some(parent) => parent.children.push(el),
                        None => {
                            root.get_or_insert(el);
                        }
                    }
                }
            }
            Event::Text(t) => {
                if let Some(el) = stack.last_mut() {
                    el.text.push_str(&t.xml10_content());
                }
            }
            Event::CData(t) => {
                if let Some(el) = stack.last_mut() {
                    el.text.push_str(&t.xml10_content());
                }
            }
            Event::GeneralRef(r) => {
                let resolved = if r.is_char_ref() {
                    r.resolve_char_ref().ok().flatten().map(String::from)
                } else {
                    quick_xml::escape::resolve_predefined_entity(&r).map(String::from)
                };
                // An entity no DTD declares is kept as written, as lenient readers do.
                let s = resolved.unwrap_or_else(|| format!("&{};", &*r));
                if let Some(el) = stack.last_mut() {
                    el.text.push_str(&s);
                }
            }
            Event::Eof => break,
            Event::Comment(_) | Event::Decl(_) | Event::PI(_) | Event::DocType(_) => {}
        }
    }
    if let Some(open) = stack.last() {
        let (line, column) = index.locate(text.len());
        return Err(XmlError {
            line,
            column,
            message: format!(
                "the document ends inside <{}> (opened at line {}): the file is truncated or \
                 an end tag is missing",
                open.name, open.line
            ),
        });
    }
    root.ok_or_else(|| XmlError {
        line: 1,
        column: 1,
        message: "no root element".to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builds_the_tree_with_lines_text_and_entities() {
        let doc = "<?xml version=\"1.0\"?>\n<a x=\"1 &amp; 2\">\n  <!-- note -->\n  <b>t &lt; 3&#x41; & &odd;</b>\n  <c/>\n</a>\n";
        let root = parse(doc).unwrap();
        assert_eq!(root.name, "a");
        assert_eq!(root.line, 2);
        assert_eq!(root.attr("x"), Some("1 & 2"));
        assert_eq!(root.children.len(), 2);
        let b = root.child("b").unwrap();
        assert_eq!((b.trimmed(), b.line), ("t < 3A & &odd;", 4));
        assert_eq!(root.child("c").unwrap().line, 5);
    }

    #[test]
    fn truncated_and_mismatched_documents_are_errors_with_positions() {
        let e = parse("<a>\n  <b>1</b>\n  <c>").unwrap_err();
        assert_eq!(e.line, 3);
        assert!(
            e.message.contains("ends inside <c> (opened at line 3)"),
            "{e:?}"
        );
        let e = parse("<a>\n <b>1</c>\n</a>").unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.message.contains('c'), "{e:?}");
        let e = parse("<a>\n <b x=1/></a>").unwrap_err();
        assert_eq!(e.line, 2, "{e:?}");
        assert!(parse("").is_err());
    }
}
