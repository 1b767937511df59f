//! Reading OpenSim's XML documents (`.osim`, `FunctionBasedPathSet`): elements, their
//! properties with the defaults of their class, and errors that name the file, the line and
//! the element.

use std::path::{Path, PathBuf};

use roxmltree::{Document, Node};

use crate::error::{Error, Result};

/// The text of an OpenSim XML file, read whole (the parsed tree borrows it).
pub(super) struct XmlFile {
    pub path: PathBuf,
    pub text: String,
}

impl XmlFile {
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(XmlFile {
            path: path.to_path_buf(),
            text,
        })
    }

    /// The parsed tree and its `<OpenSimDocument>` root, refusing documents written before
    /// OpenSim 4.0 (their property names differ; OpenSim converts them when it opens them).
    pub fn parse(&self) -> Result<Source<'_>> {
        let document = Document::parse(&self.text).map_err(|e| Error::DataFile {
            path: self.path.clone(),
            line: Some(e.pos().row as usize),
            message: format!("not well-formed XML: {e}"),
        })?;
        let source = Source {
            path: &self.path,
            document,
        };
        let root = source.document.root_element();
        if root.tag_name().name() != "OpenSimDocument" {
            return Err(source.error(
                root,
                format!(
                    "the root element is <{}>, not <OpenSimDocument>: this is not an OpenSim file",
                    root.tag_name().name()
                ),
            ));
        }
        let version = root.attribute("Version").unwrap_or("");
        match version.trim().parse::<u32>() {
            Ok(v) if v >= 40000 => Ok(source),
            _ => Err(source.error(
                root,
                format!(
                    "<OpenSimDocument Version=\"{version}\"> is older than OpenSim 4.0; open the \
                     file in OpenSim 4 and save it again"
                ),
            )),
        }
    }
}

/// A parsed OpenSim document and its file, for errors with line numbers.
pub(super) struct Source<'a> {
    pub path: &'a Path,
    pub document: Document<'a>,
}

impl<'a> Source<'a> {
    /// The 1-based line on which `node` starts.
    pub fn line(&self, node: Node) -> usize {
        self.document.text_pos_at(node.range().start).row as usize
    }

    /// Bad input at `node`.
    pub fn error(&self, node: Node, message: impl Into<String>) -> Error {
        Error::DataFile {
            path: self.path.to_path_buf(),
            line: Some(self.line(node)),
            message: message.into(),
        }
    }

    /// The text of property `tag` of `element` (trimmed), or `None` when the element omits it
    /// (then the class's default applies).
    pub fn text<'n>(&self, element: Node<'n, 'a>, tag: &str) -> Option<(&'n str, Node<'n, 'a>)> {
        child(element, tag).map(|node| (node.text().unwrap_or("").trim(), node))
    }

    /// Property `tag` of `element` as a number, or `default` when omitted.
    pub fn number(&self, element: Node, tag: &str, default: f64) -> Result<f64> {
        match self.text(element, tag) {
            None => Ok(default),
            Some((text, node)) => parse_number(text).ok_or_else(|| {
                self.error(
                    node,
                    format!(
                        "<{tag}> of {} must be a number, got '{text}'",
                        describe(element)
                    ),
                )
            }),
        }
    }

    /// Property `tag` of `element` as a list of numbers (empty when omitted).
    pub fn numbers(&self, element: Node, tag: &str) -> Result<Vec<f64>> {
        let Some((text, node)) = self.text(element, tag) else {
            return Ok(Vec::new());
        };
        text.split_whitespace()
            .map(|word| {
                parse_number(word).ok_or_else(|| {
                    self.error(
                        node,
                        format!(
                            "<{tag}> of {} must be numbers separated by spaces, got '{word}'",
                            describe(element)
                        ),
                    )
                })
            })
            .collect()
    }

    /// Property `tag` of `element` as an integer, or `default` when omitted.
    pub fn integer(&self, element: Node, tag: &str, default: i64) -> Result<i64> {
        match self.text(element, tag) {
            None => Ok(default),
            Some((text, node)) => text.parse::<i64>().map_err(|_| {
                self.error(
                    node,
                    format!(
                        "<{tag}> of {} must be an integer, got '{text}'",
                        describe(element)
                    ),
                )
            }),
        }
    }

    /// Property `tag` of `element` as a flag (`true`/`false`, as OpenSim writes them), or
    /// `default` when omitted.
    pub fn flag(&self, element: Node, tag: &str, default: bool) -> Result<bool> {
        match self.text(element, tag) {
            None => Ok(default),
            Some((text, node)) => match text.to_ascii_lowercase().as_str() {
                "true" | "1" => Ok(true),
                "false" | "0" => Ok(false),
                _ => Err(self.error(
                    node,
                    format!(
                        "<{tag}> of {} must be true or false, got '{text}'",
                        describe(element)
                    ),
                )),
            },
        }
    }
}

/// A number as OpenSim writes it (`inf` and `-inf` included), never NaN.
fn parse_number(text: &str) -> Option<f64> {
    text.parse::<f64>().ok().filter(|x| !x.is_nan())
}

/// The first element child of `node` named `tag`.
pub(super) fn child<'n, 'a>(node: Node<'n, 'a>, tag: &str) -> Option<Node<'n, 'a>> {
    node.children()
        .find(|c| c.is_element() && c.tag_name().name() == tag)
}

/// The element children of `node`.
pub(super) fn elements<'n, 'a>(node: Node<'n, 'a>) -> impl Iterator<Item = Node<'n, 'a>> {
    node.children().filter(|c| c.is_element())
}

/// The objects of an OpenSim set element (`<JointSet><objects>…</objects></JointSet>`).
pub(super) fn set_objects<'n, 'a>(set: Node<'n, 'a>) -> impl Iterator<Item = Node<'n, 'a>> {
    child(set, "objects").into_iter().flat_map(elements)
}

/// `<Class name="…">` as an error message names it.
pub(super) fn describe(element: Node) -> String {
    match element.attribute("name") {
        Some(name) => format!("<{} name=\"{name}\">", element.tag_name().name()),
        None => format!("<{}>", element.tag_name().name()),
    }
}
