//! The XML layer of the POMDPX reader: quick-xml's events made into a
//! small tree of elements, each with its byte offset in the text, so that
//! the later stages can look children up by name and report positions.

use quick_xml::XmlVersion;
use quick_xml::events::{BytesStart, Event};

use crate::error::{Error, Result, SourcePos, echo};

/// The deepest nesting a POMDPX file needs is six elements
/// (`pomdpx/StateTransitionFunction/CondProb/Parameter/Entry/Instance`);
/// deeper files are refused, so that neither the reader nor the tree's drop
/// recurses without bound.
const MAX_DEPTH: usize = 16;

/// Bytes of the tree per element beyond its text: the node, its name and
/// its place in the parent's list (for the memory estimate).
pub(super) const BYTES_PER_ELEMENT: u64 = 160;

/// One element: its name, attributes, child elements and the text directly
/// inside it (entities resolved, CDATA included), and where it starts.
#[derive(Debug)]
pub(super) struct Node {
    pub name: String,
    pub attributes: Vec<(String, String)>,
    pub children: Vec<Node>,
    pub text: String,
    /// The byte offset of its `<` in the text.
    pub offset: usize,
}

impl Node {
    fn new(e: &BytesStart<'_>, offset: usize, at: &Located<'_>) -> Result<Self> {
        let mut attributes = Vec::new();
        for a in e.attributes() {
            let a = a.map_err(|err| at.error_at(offset, format!("malformed attribute: {err}")))?;
            let value = a
                .normalized_value(XmlVersion::Implicit1_0)
                .map_err(|err| at.error_at(offset, format!("attribute `{}`: {err}", echo(a.key.as_ref()))))?;
            attributes.push((a.key.as_ref().to_string(), value.into_owned()));
        }
        Ok(Self {
            name: e.name().as_ref().to_string(),
            attributes,
            children: Vec::new(),
            text: String::new(),
            offset,
        })
    }

    /// The value of attribute `name`, if the element has it.
    pub fn attribute(&self, name: &str) -> Option<&str> {
        self.attributes.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
    }

    /// The child elements named `name`, in order.
    pub fn children_named<'n, 'q>(&'n self, name: &'q str) -> impl Iterator<Item = &'n Node> + use<'n, 'q> {
        self.children.iter().filter(move |c| c.name == name)
    }
}

/// The text being read and its name, for positions and errors.
#[derive(Clone, Copy)]
pub(super) struct Located<'t> {
    pub text: &'t str,
    pub file: &'t str,
}

impl Located<'_> {
    /// The position of byte `offset`.
    pub fn pos(&self, offset: usize) -> SourcePos {
        SourcePos::at_offset(self.file, self.text, offset)
    }

    /// A parse error at byte `offset`.
    pub fn error_at(&self, offset: usize, message: impl Into<String>) -> Error {
        Error::parse(self.pos(offset), message)
    }

    /// A parse error at element `node`.
    pub fn error(&self, node: &Node, message: impl Into<String>) -> Error {
        self.error_at(node.offset, message)
    }
}

/// The document's root element and the number of elements read.
pub(super) fn parse(at: &Located<'_>) -> Result<(Node, u64)> {
    if let Some(bad) = crate::format::non_xml_char(at.text) {
        return Err(at.error_at(bad.offset, bad.to_string()));
    }
    let mut reader = quick_xml::Reader::from_str(at.text);
    let mut open: Vec<Node> = Vec::new();
    let mut root: Option<Node> = None;
    let mut elements = 0u64;
    let offset_of = |p: u64| usize::try_from(p).unwrap_or(usize::MAX);
    loop {
        let offset = offset_of(reader.buffer_position());
        let event = reader.read_event().map_err(|e| {
            let err_at = offset_of(reader.error_position());
            at.error_at(err_at, format!("malformed XML: {e}"))
        })?;
        let outside = |what: &str| at.error_at(offset, format!("{what} outside the <pomdpx> element"));
        match event {
            Event::Start(_) | Event::Empty(_) if root.is_some() => {
                return Err(at.error_at(offset, "a second root element: a POMDPX file has one <pomdpx> element"));
            }
            Event::Start(e) => {
                if open.len() >= MAX_DEPTH {
                    return Err(at.error_at(
                        offset,
                        format!("elements nested more than {MAX_DEPTH} deep; a POMDPX file needs six levels"),
                    ));
                }
                open.push(Node::new(&e, offset, at)?);
                elements += 1;
            }
            Event::Empty(e) => {
                let node = Node::new(&e, offset, at)?;
                elements += 1;
                match open.last_mut() {
                    Some(parent) => parent.children.push(node),
                    None => root = Some(node),
                }
            }
            Event::End(_) => {
                // quick-xml checks that the name matches the open element.
                let Some(node) = open.pop() else {
                    return Err(at.error_at(offset, "a closing tag without an opening one"));
                };
                match open.last_mut() {
                    Some(parent) => parent.children.push(node),
                    None => root = Some(node),
                }
            }
            Event::Text(t) => {
                let content = t.xml_content(XmlVersion::Implicit1_0);
                match open.last_mut() {
                    Some(node) => node.text.push_str(&content),
                    None if content.trim().is_empty() => {}
                    None => return Err(outside("text")),
                }
            }
            Event::CData(t) => match open.last_mut() {
                Some(node) => node.text.push_str(&t.xml_content(XmlVersion::Implicit1_0)),
                None => return Err(outside("a CDATA section")),
            },
            Event::GeneralRef(r) => {
                let name = r.xml_content(XmlVersion::Implicit1_0);
                let resolved = if r.is_char_ref() {
                    r.resolve_char_ref()
                        .ok()
                        .flatten()
                        .map(String::from)
                        .ok_or_else(|| at.error_at(offset, format!("`&{};` is not a character", echo(&name))))?
                } else {
                    quick_xml::escape::resolve_predefined_entity(&name)
                        .map(String::from)
                        .ok_or_else(|| {
                            at.error_at(
                                offset,
                                format!(
                                    "unknown entity `&{};`: a POMDPX file may use only &lt; &gt; &amp; &quot; &apos; and character references",
                                    echo(&name)
                                ),
                            )
                        })?
                };
                match open.last_mut() {
                    Some(node) => node.text.push_str(&resolved),
                    None => return Err(outside("an entity reference")),
                }
            }
            Event::Comment(_) | Event::Decl(_) | Event::PI(_) | Event::DocType(_) => {}
            Event::Eof => {
                if let Some(node) = open.last() {
                    return Err(at.error(node, format!("<{}> is never closed", echo(&node.name))));
                }
                return match root {
                    Some(root) => Ok((root, elements)),
                    None => Err(at.error_at(0, "no <pomdpx> element: the text holds no XML element")),
                };
            }
        }
    }
}
