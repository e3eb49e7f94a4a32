//! RON with source positions: a parser into a tree that remembers where every value is, and a
//! serde deserializer over that tree.
//!
//! The `ron` crate writes our configs and stops at the first problem when reading, with no
//! position for semantic errors. A face config needs more: *every* unknown field reported with
//! its line, column and the nearest valid name, and later checks (an index out of range, an
//! unknown feature point) pointing at the value that is wrong. So configs are read here; what
//! they may hold is what `ron` writes (structs named or not, tuples, lists, maps, options,
//! enums, strings with escapes, raw strings, chars, numbers, comments), and `params` fields keep
//! their raw RON text as a [`ron::value::RawValue`].

use std::cell::RefCell;
use std::fmt;
use std::ops::Range;
use std::path::Path;

use serde::de::{self, DeserializeSeed, IntoDeserializer, Visitor};

use crate::diag::{Location, nearest};

/// A parsed RON value with the byte range it came from.
#[derive(Clone, PartialEq, Debug)]
pub struct Node {
    /// What the value is.
    pub kind: NodeKind,
    /// Byte range in the source text.
    pub span: Range<usize>,
}

/// The kinds of RON values.
#[derive(Clone, PartialEq, Debug)]
pub enum NodeKind {
    /// `true` or `false`.
    Bool(bool),
    /// A number without fraction or exponent.
    Integer(i128),
    /// Any other number, `inf` and `NaN` included.
    Float(f64),
    /// A string.
    Str(String),
    /// A character literal.
    Char(char),
    /// `[a, b]`.
    List(Vec<Node>),
    /// `{k: v}`.
    Map(Vec<(Node, Node)>),
    /// `(a, b)` or `Name(a, b)`; `Some(x)` and newtype variants are named tuples.
    Tuple(Option<String>, Vec<Node>),
    /// `(a: 1)` or `Name(a: 1)`.
    Struct(Option<String>, Vec<Field>),
    /// A bare identifier: `None`, a unit variant, a unit struct.
    Ident(String),
    /// `()`.
    Unit,
}

/// One `name: value` of a struct.
#[derive(Clone, PartialEq, Debug)]
pub struct Field {
    /// The field name.
    pub name: String,
    /// Where the name is.
    pub name_span: Range<usize>,
    /// The value.
    pub value: Node,
}

/// A step in a path from the root of a config to a value.
#[derive(Clone, PartialEq, Eq, Debug)]
pub enum Step {
    /// A struct field.
    Field(&'static str),
    /// An element of a list or tuple.
    Index(usize),
}

impl Node {
    /// The value at the end of `path`, or the deepest value on the way that exists (a field
    /// left to its default has no place in the file; its struct does).
    pub fn locate(&self, path: &[Step]) -> &Node {
        let mut node = self;
        for step in path {
            let next = match (step, &node.kind) {
                (Step::Field(name), NodeKind::Struct(_, fields)) => {
                    fields.iter().find(|f| f.name == *name).map(|f| &f.value)
                }
                (Step::Index(i), NodeKind::List(items) | NodeKind::Tuple(_, items)) => {
                    items.get(*i)
                }
                // An enum variant wrapping one value: look inside it.
                (Step::Index(i), NodeKind::Struct(_, fields)) => fields.get(*i).map(|f| &f.value),
                _ => None,
            };
            match next {
                Some(next) => node = next,
                None => break,
            }
        }
        node
    }
}

/// A problem at a byte range of the source.
#[derive(Clone, PartialEq, Eq, Debug)]
pub struct SpannedError {
    /// What is wrong.
    pub message: String,
    /// Where (byte range); `None` until the deserializer attaches the span of the value it was
    /// working on.
    pub span: Option<Range<usize>>,
}

impl SpannedError {
    fn at(span: Range<usize>, message: impl Into<String>) -> SpannedError {
        SpannedError {
            message: message.into(),
            span: Some(span),
        }
    }

    fn or_at(mut self, span: &Range<usize>) -> SpannedError {
        self.span.get_or_insert_with(|| span.clone());
        self
    }
}

impl fmt::Display for SpannedError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for SpannedError {}

impl de::Error for SpannedError {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        SpannedError {
            message: msg.to_string(),
            span: None,
        }
    }
}

/// Parses RON text into a [`Node`] tree.
pub fn parse(text: &str) -> Result<Node, SpannedError> {
    let mut parser = Parser {
        text,
        pos: 0,
        depth: 0,
    };
    parser.skip_trivia()?;
    let node = parser.value()?;
    parser.skip_trivia()?;
    if parser.pos < text.len() {
        return Err(parser.unexpected("the end of the file"));
    }
    Ok(node)
}

struct Parser<'t> {
    text: &'t str,
    pos: usize,
    /// How many values enclose the one being read.
    depth: usize,
}

fn is_ident_start(c: char) -> bool {
    c.is_ascii_alphabetic() || c == '_'
}

fn is_ident_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

impl<'t> Parser<'t> {
    fn peek(&self) -> Option<char> {
        self.text[self.pos..].chars().next()
    }

    fn rest(&self) -> &'t str {
        &self.text[self.pos..]
    }

    /// What stands at the cursor, for "found …".
    fn found(&self) -> String {
        match self.peek() {
            None => "the end of the file".to_owned(),
            Some(c) if is_ident_start(c) => {
                let word: String = self
                    .rest()
                    .chars()
                    .take_while(|&c| is_ident_char(c))
                    .collect();
                format!("`{word}`")
            }
            Some(c) => format!("`{c}`"),
        }
    }

    fn unexpected(&self, expected: &str) -> SpannedError {
        let end = self.pos + self.peek().map_or(0, char::len_utf8);
        SpannedError::at(
            self.pos..end,
            format!("expected {expected}, found {}", self.found()),
        )
    }

    fn skip_trivia(&mut self) -> Result<(), SpannedError> {
        loop {
            let rest = self.rest();
            let trimmed = rest.trim_start();
            self.pos += rest.len() - trimmed.len();
            if trimmed.starts_with("//") {
                self.pos += trimmed.find('\n').unwrap_or(trimmed.len());
            } else if trimmed.starts_with("/*") {
                self.block_comment()?;
            } else {
                return Ok(());
            }
        }
    }

    fn block_comment(&mut self) -> Result<(), SpannedError> {
        let start = self.pos;
        let mut depth = 0;
        while self.pos < self.text.len() {
            let rest = self.rest();
            if rest.starts_with("/*") {
                depth += 1;
                self.pos += 2;
            } else if rest.starts_with("*/") {
                depth -= 1;
                self.pos += 2;
                if depth == 0 {
                    return Ok(());
                }
            } else {
                self.pos += rest.chars().next().map_or(1, char::len_utf8);
            }
        }
        Err(SpannedError::at(
            start..start + 2,
            "expected `*/` closing this comment, found the end of the file",
        ))
    }

    fn eat(&mut self, c: char) -> Result<bool, SpannedError> {
        self.skip_trivia()?;
        if self.peek() == Some(c) {
            self.pos += c.len_utf8();
            Ok(true)
        } else {
            Ok(false)
        }
    }

    fn value(&mut self) -> Result<Node, SpannedError> {
        self.skip_trivia()?;
        if self.depth >= crate::limits::MAX_NESTING {
            return Err(self.unexpected(&format!(
                "values nested at most {} deep (limits::MAX_NESTING)",
                crate::limits::MAX_NESTING
            )));
        }
        self.depth += 1;
        let node = self.value_here();
        self.depth -= 1;
        node
    }

    fn value_here(&mut self) -> Result<Node, SpannedError> {
        let start = self.pos;
        let kind = match self.peek() {
            Some('[') => self.list()?,
            Some('{') => self.map()?,
            Some('(') => self.parenthesised(None)?,
            Some('"') => NodeKind::Str(self.string()?),
            Some('\'') => self.char_literal()?,
            Some('r') if self.rest().starts_with("r\"") || self.rest().starts_with("r#") => {
                NodeKind::Str(self.raw_string()?)
            }
            Some(c) if c.is_ascii_digit() || c == '-' || c == '+' || c == '.' => self.number()?,
            Some(c) if is_ident_start(c) => self.identified()?,
            _ => return Err(self.unexpected("a value")),
        };
        Ok(Node {
            kind,
            span: start..self.pos,
        })
    }

    /// A comma-separated sequence up to `close`, each element read by `element`.
    fn sequence<T>(
        &mut self,
        close: char,
        mut element: impl FnMut(&mut Self) -> Result<T, SpannedError>,
    ) -> Result<Vec<T>, SpannedError> {
        let mut items = Vec::new();
        loop {
            if self.eat(close)? {
                return Ok(items);
            }
            items.push(element(self)?);
            if !self.eat(',')? {
                return if self.eat(close)? {
                    Ok(items)
                } else {
                    Err(self.unexpected(&format!("`,` or `{close}`")))
                };
            }
        }
    }

    fn list(&mut self) -> Result<NodeKind, SpannedError> {
        self.pos += 1;
        Ok(NodeKind::List(self.sequence(']', Self::value)?))
    }

    fn map(&mut self) -> Result<NodeKind, SpannedError> {
        self.pos += 1;
        let entries = self.sequence('}', |p| {
            let key = p.value()?;
            if !p.eat(':')? {
                return Err(p.unexpected("`:` after the map key"));
            }
            Ok((key, p.value()?))
        })?;
        Ok(NodeKind::Map(entries))
    }

    /// After an optional name: `(`…`)` holding struct fields, tuple items, or nothing.
    fn parenthesised(&mut self, name: Option<String>) -> Result<NodeKind, SpannedError> {
        self.pos += 1;
        self.skip_trivia()?;
        if self.is_field_start() {
            let fields = self.sequence(')', Self::field)?;
            return Ok(NodeKind::Struct(name, fields));
        }
        let items = self.sequence(')', Self::value)?;
        Ok(match (name, items.is_empty()) {
            (None, true) => NodeKind::Unit,
            (name, _) => NodeKind::Tuple(name, items),
        })
    }

    /// Whether the cursor is at `identifier :` (and not `identifier ::`).
    fn is_field_start(&self) -> bool {
        let rest = self.rest();
        if !rest.starts_with(is_ident_start) || rest.starts_with("r#") {
            return false;
        }
        let after = rest.trim_start_matches(is_ident_char).trim_start();
        after.starts_with(':') && !after.starts_with("::")
    }

    fn identifier(&mut self) -> String {
        let rest = self.rest();
        let len = rest.len() - rest.trim_start_matches(is_ident_char).len();
        self.pos += len;
        rest[..len].to_owned()
    }

    fn field(&mut self) -> Result<Field, SpannedError> {
        self.skip_trivia()?;
        if !self.is_field_start() {
            return Err(self.unexpected("a field `name: value`"));
        }
        let start = self.pos;
        let name = self.identifier();
        let name_span = start..self.pos;
        self.eat(':')?;
        Ok(Field {
            name,
            name_span,
            value: self.value()?,
        })
    }

    fn identified(&mut self) -> Result<NodeKind, SpannedError> {
        let name = self.identifier();
        match name.as_str() {
            "true" => return Ok(NodeKind::Bool(true)),
            "false" => return Ok(NodeKind::Bool(false)),
            "inf" => return Ok(NodeKind::Float(f64::INFINITY)),
            "NaN" => return Ok(NodeKind::Float(f64::NAN)),
            _ => {}
        }
        self.skip_trivia()?;
        if self.peek() == Some('(') {
            self.parenthesised(Some(name))
        } else {
            Ok(NodeKind::Ident(name))
        }
    }

    fn number(&mut self) -> Result<NodeKind, SpannedError> {
        let start = self.pos;
        let rest = self.rest();
        let len = rest
            .char_indices()
            .find(|&(i, c)| {
                let sign_ok = (c == '-' || c == '+')
                    && (i == 0 || matches!(rest[..i].chars().last(), Some('e' | 'E')));
                !(c.is_ascii_alphanumeric() || c == '.' || c == '_' || sign_ok)
            })
            .map_or(rest.len(), |(i, _)| i);
        let literal = &rest[..len];
        self.pos += len;
        let cleaned = literal.replace('_', "");
        let unsigned = cleaned.trim_start_matches(['-', '+']);
        let kind = if unsigned == "inf" {
            Some(NodeKind::Float(if cleaned.starts_with('-') {
                f64::NEG_INFINITY
            } else {
                f64::INFINITY
            }))
        } else if let Some(hex) = unsigned.strip_prefix("0x") {
            i128::from_str_radix(hex, 16)
                .ok()
                .map(|v| NodeKind::Integer(if cleaned.starts_with('-') { -v } else { v }))
        } else if !cleaned.contains(['.', 'e', 'E']) {
            cleaned.parse::<i128>().ok().map(NodeKind::Integer)
        } else {
            cleaned.parse::<f64>().ok().map(NodeKind::Float)
        };
        kind.ok_or_else(|| {
            SpannedError::at(
                start..self.pos,
                format!("expected a number, found `{literal}`"),
            )
        })
    }

    fn string(&mut self) -> Result<String, SpannedError> {
        let start = self.pos;
        self.pos += 1;
        let mut out = String::new();
        loop {
            let Some(c) = self.peek() else {
                return Err(SpannedError::at(
                    start..start + 1,
                    "expected `\"` closing this string, found the end of the file",
                ));
            };
            self.pos += c.len_utf8();
            match c {
                '"' => return Ok(out),
                '\\' => out.push(self.escape()?),
                c => out.push(c),
            }
        }
    }

    fn escape(&mut self) -> Result<char, SpannedError> {
        let start = self.pos - 1;
        let c = self.peek().ok_or_else(|| self.unexpected("an escape"))?;
        self.pos += c.len_utf8();
        let bad = |p: &Self| {
            SpannedError::at(
                start..p.pos,
                "expected an escape such as `\\n`, `\\\"` or `\\u{e9}`",
            )
        };
        Ok(match c {
            'n' => '\n',
            't' => '\t',
            'r' => '\r',
            '0' => '\0',
            '\\' => '\\',
            '"' => '"',
            '\'' => '\'',
            'u' => {
                let rest = self.rest();
                let body = rest
                    .strip_prefix('{')
                    .and_then(|r| r.split_once('}'))
                    .map(|(hex, _)| hex);
                let Some(hex) = body else {
                    return Err(bad(self));
                };
                self.pos += hex.len() + 2;
                u32::from_str_radix(hex, 16)
                    .ok()
                    .and_then(char::from_u32)
                    .ok_or_else(|| bad(self))?
            }
            'x' => {
                let hex = self.rest().get(..2).ok_or_else(|| bad(self))?;
                self.pos += 2;
                u8::from_str_radix(hex, 16)
                    .map(char::from)
                    .map_err(|_| bad(self))?
            }
            _ => return Err(bad(self)),
        })
    }

    fn raw_string(&mut self) -> Result<String, SpannedError> {
        let start = self.pos;
        self.pos += 1;
        let hashes = self.rest().len() - self.rest().trim_start_matches('#').len();
        self.pos += hashes;
        if self.peek() != Some('"') {
            return Err(self.unexpected("`\"` opening a raw string"));
        }
        self.pos += 1;
        let closing = format!("\"{}", "#".repeat(hashes));
        match self.rest().find(&closing) {
            Some(len) => {
                let body = self.rest()[..len].to_owned();
                self.pos += len + closing.len();
                Ok(body)
            }
            None => Err(SpannedError::at(
                start..start + 1,
                "expected the end of this raw string, found the end of the file",
            )),
        }
    }

    fn char_literal(&mut self) -> Result<NodeKind, SpannedError> {
        let start = self.pos;
        self.pos += 1;
        let c = match self.peek() {
            Some('\\') => {
                self.pos += 1;
                self.escape()?
            }
            Some(c) => {
                self.pos += c.len_utf8();
                c
            }
            None => return Err(self.unexpected("a character")),
        };
        if self.peek() != Some('\'') {
            return Err(SpannedError::at(
                start..self.pos,
                "expected `'` closing this character",
            ));
        }
        self.pos += 1;
        Ok(NodeKind::Char(c))
    }
}

/// A struct field the config's schema does not have.
#[derive(Clone, PartialEq, Eq, Debug)]
pub struct UnknownField {
    /// The name as written.
    pub name: String,
    /// Where the name is.
    pub span: Range<usize>,
    /// The fields the struct has.
    pub expected: &'static [&'static str],
}

impl UnknownField {
    /// The valid field closest to the name, when one is close enough to be a typo.
    pub fn suggestion(&self) -> Option<&'static str> {
        nearest(&self.name, self.expected)
    }
}

/// Deserializes a `T` from a parsed tree. Unknown struct fields do not stop it: they are
/// skipped and returned, so that all of them can be reported at once.
pub fn deserialize<T: de::DeserializeOwned>(
    text: &str,
    root: &Node,
) -> (Result<T, SpannedError>, Vec<UnknownField>) {
    let context = Context {
        text,
        unknown: RefCell::new(Vec::new()),
    };
    let result = T::deserialize(NodeDeserializer {
        node: root,
        context: &context,
    });
    (result, context.unknown.into_inner())
}

/// Reads a `T` from `text`, the file `path`: a syntax or type error, or the first unknown field
/// (with the nearest valid name), as `file:line:column: message`. For files that are not face
/// configs (placement rules, sweeps), which report one problem rather than all.
pub fn from_text<T: de::DeserializeOwned>(text: &str, path: &Path) -> Result<T, String> {
    let file = path.display().to_string();
    let locate = |error: SpannedError| match error.span {
        Some(span) => format!(
            "{}: {}",
            Location::of_offset(file.clone(), text, span.start),
            error.message
        ),
        None => format!("{file}: {}", error.message),
    };
    let root = parse(text).map_err(locate)?;
    let (value, unknown) = deserialize::<T>(text, &root);
    if let Some(field) = unknown.first() {
        let hint = field
            .suggestion()
            .map(|s| format!("; did you mean `{s}`?"))
            .unwrap_or_default();
        return Err(format!(
            "{}: unknown field `{}`{hint}",
            Location::of_offset(file.clone(), text, field.span.start),
            field.name
        ));
    }
    value.map_err(locate)
}

struct Context<'t> {
    text: &'t str,
    unknown: RefCell<Vec<UnknownField>>,
}

#[derive(Clone, Copy)]
struct NodeDeserializer<'a> {
    node: &'a Node,
    context: &'a Context<'a>,
}

/// ron's marker for values that must keep their source text.
const RAW_VALUE_TOKEN: &str = "$ron::private::RawValue";

impl<'a> NodeDeserializer<'a> {
    fn at(&self, node: &'a Node) -> NodeDeserializer<'a> {
        NodeDeserializer {
            node,
            context: self.context,
        }
    }

    fn span(&self) -> &Range<usize> {
        &self.node.span
    }

    fn describe(&self) -> String {
        match &self.node.kind {
            NodeKind::Bool(b) => format!("`{b}`"),
            NodeKind::Integer(i) => format!("the integer `{i}`"),
            NodeKind::Float(f) => format!("the number `{f}`"),
            NodeKind::Str(s) => format!("the string {s:?}"),
            NodeKind::Char(c) => format!("the character {c:?}"),
            NodeKind::List(_) => "a list".to_owned(),
            NodeKind::Map(_) => "a map".to_owned(),
            NodeKind::Tuple(Some(name), _) | NodeKind::Struct(Some(name), _) => {
                format!("`{name}(…)`")
            }
            NodeKind::Tuple(None, _) => "a tuple".to_owned(),
            NodeKind::Struct(None, _) => "a struct".to_owned(),
            NodeKind::Ident(name) => format!("`{name}`"),
            NodeKind::Unit => "`()`".to_owned(),
        }
    }

    fn mismatch(&self, expected: &str) -> SpannedError {
        SpannedError::at(
            self.span().clone(),
            format!("expected {expected}, found {}", self.describe()),
        )
    }

    /// Visits a struct's fields as a map. With `fields`, names outside it are recorded as
    /// unknown and skipped; without, every field is passed on.
    fn visit_struct<V: Visitor<'a>>(
        self,
        fields: Option<&'static [&'static str]>,
        visitor: V,
    ) -> Result<V::Value, SpannedError> {
        let given: &'a [Field] = match &self.node.kind {
            NodeKind::Struct(_, fields) => fields,
            NodeKind::Unit | NodeKind::Ident(_) => &[],
            NodeKind::Tuple(_, items) if items.is_empty() => &[],
            _ => return Err(self.mismatch("a struct `(field: value, …)`")),
        };
        let mut known = Vec::with_capacity(given.len());
        for (i, field) in given.iter().enumerate() {
            if given[..i].iter().any(|f| f.name == field.name) {
                return Err(SpannedError::at(
                    field.name_span.clone(),
                    format!("duplicate field `{}`", field.name),
                ));
            }
            match fields {
                Some(expected) if !expected.contains(&field.name.as_str()) => {
                    self.context.unknown.borrow_mut().push(UnknownField {
                        name: field.name.clone(),
                        span: field.name_span.clone(),
                        expected,
                    });
                }
                _ => known.push(field),
            }
        }
        let access = FieldAccess {
            fields: known.into_iter(),
            value: None,
            context: self.context,
        };
        visitor.visit_map(access)
    }
}

macro_rules! forward_to_any {
    ($($method:ident)*) => {
        $(fn $method<V: Visitor<'a>>(self, visitor: V) -> Result<V::Value, SpannedError> {
            self.deserialize_any(visitor)
        })*
    };
}

impl<'a> de::Deserializer<'a> for NodeDeserializer<'a> {
    type Error = SpannedError;

    fn deserialize_any<V: Visitor<'a>>(self, visitor: V) -> Result<V::Value, SpannedError> {
        let result = match &self.node.kind {
            NodeKind::Bool(b) => visitor.visit_bool(*b),
            NodeKind::Integer(i) => match (i64::try_from(*i), u64::try_from(*i)) {
                (Ok(v), _) => visitor.visit_i64(v),
                (_, Ok(v)) => visitor.visit_u64(v),
                _ => visitor.visit_i128(*i),
            },
            NodeKind::Float(f) => visitor.visit_f64(*f),
            NodeKind::Str(s) => visitor.visit_str(s),
            NodeKind::Char(c) => visitor.visit_char(*c),
            NodeKind::List(items) | NodeKind::Tuple(_, items) => visitor.visit_seq(Items {
                items: items.iter(),
                context: self.context,
            }),
            NodeKind::Map(entries) => visitor.visit_map(Entries {
                entries: entries.iter(),
                value: None,
                context: self.context,
            }),
            NodeKind::Struct(..) => self.visit_struct(None, visitor),
            NodeKind::Ident(name) if name == "None" => visitor.visit_none(),
            NodeKind::Ident(name) => visitor.visit_str(name),
            NodeKind::Unit => visitor.visit_unit(),
        };
        result.map_err(|e| e.or_at(self.span()))
    }

    fn deserialize_option<V: Visitor<'a>>(self, visitor: V) -> Result<V::Value, SpannedError> {
        let result = match &self.node.kind {
            NodeKind::Ident(name) if name == "None" => visitor.visit_none(),
            NodeKind::Tuple(Some(name), items) if name == "Some" && items.len() == 1 => {
                visitor.visit_some(self.at(&items[0]))
            }
            // `Some` may be left out: a bare value is read as present.
            _ => visitor.visit_some(self),
        };
        result.map_err(|e| e.or_at(self.span()))
    }

    fn deserialize_newtype_struct<V: Visitor<'a>>(
        self,
        name: &'static str,
        visitor: V,
    ) -> Result<V::Value, SpannedError> {
        let result = if name == RAW_VALUE_TOKEN {
            visitor.visit_str(&self.context.text[self.span().clone()])
        } else {
            match &self.node.kind {
                NodeKind::Tuple(_, items) if items.len() == 1 => {
                    visitor.visit_newtype_struct(self.at(&items[0]))
                }
                _ => visitor.visit_newtype_struct(self),
            }
        };
        result.map_err(|e| e.or_at(self.span()))
    }

    fn deserialize_struct<V: Visitor<'a>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, SpannedError> {
        self.visit_struct(Some(fields), visitor)
            .map_err(|e| e.or_at(self.span()))
    }

    fn deserialize_enum<V: Visitor<'a>>(
        self,
        _name: &'static str,
        variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, SpannedError> {
        let name = match &self.node.kind {
            NodeKind::Ident(name)
            | NodeKind::Tuple(Some(name), _)
            | NodeKind::Struct(Some(name), _) => name,
            _ => {
                let names: Vec<String> = variants.iter().map(|v| format!("`{v}`")).collect();
                return Err(self.mismatch(&format!("one of {}", names.join(", "))));
            }
        };
        if !variants.contains(&name.as_str()) {
            let names: Vec<String> = variants.iter().map(|v| format!("`{v}`")).collect();
            let hint = nearest(name, variants)
                .map(|n| format!(" (did you mean `{n}`?)"))
                .unwrap_or_default();
            let name_span = self.span().start..self.span().start + name.len();
            return Err(SpannedError::at(
                name_span,
                format!(
                    "unknown variant `{name}`, expected one of {}{hint}",
                    names.join(", ")
                ),
            ));
        }
        visitor
            .visit_enum(Variant { de: self, name })
            .map_err(|e| e.or_at(self.span()))
    }

    fn deserialize_ignored_any<V: Visitor<'a>>(self, visitor: V) -> Result<V::Value, SpannedError> {
        visitor.visit_unit()
    }

    fn deserialize_unit<V: Visitor<'a>>(self, visitor: V) -> Result<V::Value, SpannedError> {
        match &self.node.kind {
            NodeKind::Unit => visitor.visit_unit(),
            _ => Err(self.mismatch("`()`")),
        }
    }

    fn deserialize_unit_struct<V: Visitor<'a>>(
        self,
        _name: &'static str,
        visitor: V,
    ) -> Result<V::Value, SpannedError> {
        match &self.node.kind {
            NodeKind::Unit | NodeKind::Ident(_) => visitor.visit_unit(),
            _ => Err(self.mismatch("a unit struct")),
        }
    }

    fn deserialize_tuple<V: Visitor<'a>>(
        self,
        _len: usize,
        visitor: V,
    ) -> Result<V::Value, SpannedError> {
        self.deserialize_seq(visitor)
    }

    fn deserialize_tuple_struct<V: Visitor<'a>>(
        self,
        _name: &'static str,
        _len: usize,
        visitor: V,
    ) -> Result<V::Value, SpannedError> {
        self.deserialize_seq(visitor)
    }

    fn deserialize_seq<V: Visitor<'a>>(self, visitor: V) -> Result<V::Value, SpannedError> {
        match &self.node.kind {
            NodeKind::List(items) | NodeKind::Tuple(_, items) => visitor
                .visit_seq(Items {
                    items: items.iter(),
                    context: self.context,
                })
                .map_err(|e| e.or_at(self.span())),
            NodeKind::Unit => visitor.visit_seq(Items {
                items: [].iter(),
                context: self.context,
            }),
            _ => Err(self.mismatch("a list `[…]`")),
        }
    }

    fn deserialize_map<V: Visitor<'a>>(self, visitor: V) -> Result<V::Value, SpannedError> {
        match &self.node.kind {
            NodeKind::Map(entries) => visitor
                .visit_map(Entries {
                    entries: entries.iter(),
                    value: None,
                    context: self.context,
                })
                .map_err(|e| e.or_at(self.span())),
            _ => Err(self.mismatch("a map `{key: value, …}`")),
        }
    }

    fn deserialize_identifier<V: Visitor<'a>>(self, visitor: V) -> Result<V::Value, SpannedError> {
        match &self.node.kind {
            NodeKind::Ident(name) | NodeKind::Str(name) => visitor.visit_str(name),
            _ => Err(self.mismatch("a name")),
        }
    }

    forward_to_any! {
        deserialize_bool deserialize_i8 deserialize_i16 deserialize_i32 deserialize_i64
        deserialize_i128 deserialize_u8 deserialize_u16 deserialize_u32 deserialize_u64
        deserialize_u128 deserialize_f32 deserialize_f64 deserialize_char deserialize_str
        deserialize_string deserialize_bytes deserialize_byte_buf
    }
}

struct Items<'a> {
    items: std::slice::Iter<'a, Node>,
    context: &'a Context<'a>,
}

impl<'a> de::SeqAccess<'a> for Items<'a> {
    type Error = SpannedError;

    fn next_element_seed<T: DeserializeSeed<'a>>(
        &mut self,
        seed: T,
    ) -> Result<Option<T::Value>, SpannedError> {
        match self.items.next() {
            Some(node) => seed
                .deserialize(NodeDeserializer {
                    node,
                    context: self.context,
                })
                .map(Some)
                .map_err(|e| e.or_at(&node.span)),
            None => Ok(None),
        }
    }

    fn size_hint(&self) -> Option<usize> {
        Some(self.items.len())
    }
}

struct Entries<'a> {
    entries: std::slice::Iter<'a, (Node, Node)>,
    value: Option<&'a Node>,
    context: &'a Context<'a>,
}

impl<'a> de::MapAccess<'a> for Entries<'a> {
    type Error = SpannedError;

    fn next_key_seed<K: DeserializeSeed<'a>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, SpannedError> {
        let Some((key, value)) = self.entries.next() else {
            return Ok(None);
        };
        self.value = Some(value);
        seed.deserialize(NodeDeserializer {
            node: key,
            context: self.context,
        })
        .map(Some)
        .map_err(|e| e.or_at(&key.span))
    }

    fn next_value_seed<V: DeserializeSeed<'a>>(
        &mut self,
        seed: V,
    ) -> Result<V::Value, SpannedError> {
        let node = self
            .value
            .take()
            .expect("serde asks for a value after its key");
        seed.deserialize(NodeDeserializer {
            node,
            context: self.context,
        })
        .map_err(|e| e.or_at(&node.span))
    }
}

struct FieldAccess<'a> {
    fields: std::vec::IntoIter<&'a Field>,
    value: Option<&'a Field>,
    context: &'a Context<'a>,
}

impl<'a> de::MapAccess<'a> for FieldAccess<'a> {
    type Error = SpannedError;

    fn next_key_seed<K: DeserializeSeed<'a>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, SpannedError> {
        let Some(field) = self.fields.next() else {
            return Ok(None);
        };
        self.value = Some(field);
        let key: de::value::StrDeserializer<SpannedError> = field.name.as_str().into_deserializer();
        seed.deserialize(key)
            .map(Some)
            .map_err(|e| e.or_at(&field.name_span))
    }

    fn next_value_seed<V: DeserializeSeed<'a>>(
        &mut self,
        seed: V,
    ) -> Result<V::Value, SpannedError> {
        let field = self
            .value
            .take()
            .expect("serde asks for a value after its key");
        let node = &field.value;
        seed.deserialize(NodeDeserializer {
            node,
            context: self.context,
        })
        .map_err(|e| e.or_at(&node.span))
    }
}

struct Variant<'a> {
    de: NodeDeserializer<'a>,
    name: &'a str,
}

impl<'a> de::EnumAccess<'a> for Variant<'a> {
    type Error = SpannedError;
    type Variant = NodeDeserializer<'a>;

    fn variant_seed<S: DeserializeSeed<'a>>(
        self,
        seed: S,
    ) -> Result<(S::Value, Self::Variant), SpannedError> {
        let key: de::value::StrDeserializer<SpannedError> = self.name.into_deserializer();
        Ok((seed.deserialize(key)?, self.de))
    }
}

impl<'a> de::VariantAccess<'a> for NodeDeserializer<'a> {
    type Error = SpannedError;

    fn unit_variant(self) -> Result<(), SpannedError> {
        match &self.node.kind {
            NodeKind::Ident(_) => Ok(()),
            NodeKind::Tuple(_, items) if items.is_empty() => Ok(()),
            _ => Err(self.mismatch("a variant without a value")),
        }
    }

    fn newtype_variant_seed<T: DeserializeSeed<'a>>(
        self,
        seed: T,
    ) -> Result<T::Value, SpannedError> {
        match &self.node.kind {
            NodeKind::Tuple(_, items) if items.len() == 1 => seed.deserialize(self.at(&items[0])),
            // `Variant(a: 1)` for a variant wrapping a struct: the fields are the struct's.
            NodeKind::Struct(..) => seed.deserialize(self),
            _ => Err(self.mismatch("a variant with one value `Name(value)`")),
        }
    }

    fn tuple_variant<V: Visitor<'a>>(
        self,
        _len: usize,
        visitor: V,
    ) -> Result<V::Value, SpannedError> {
        match &self.node.kind {
            NodeKind::Tuple(_, items) => visitor.visit_seq(Items {
                items: items.iter(),
                context: self.context,
            }),
            _ => Err(self.mismatch("a variant with values `Name(a, b)`")),
        }
    }

    fn struct_variant<V: Visitor<'a>>(
        self,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, SpannedError> {
        self.visit_struct(Some(fields), visitor)
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use serde::Deserialize;

    use super::*;

    #[derive(Debug, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Demo {
        name: String,
        #[serde(default)]
        weights: Vec<f32>,
        point: (f32, f32, f32),
        mode: Mode,
        faps: BTreeMap<u32, f32>,
        maybe: Option<u32>,
        #[serde(default)]
        params: Option<Box<ron::value::RawValue>>,
    }

    #[derive(Debug, PartialEq, Deserialize)]
    enum Mode {
        Radius(f32),
        Indices(Vec<u32>),
        Off,
    }

    fn read<T: de::DeserializeOwned>(text: &str) -> (Result<T, SpannedError>, Vec<UnknownField>) {
        let root = parse(text).unwrap();
        deserialize(text, &root)
    }

    #[test]
    fn reads_what_ron_writes() {
        let text = r#"Demo( // a comment
            name: "a \"b\"\n", weights: [1, 2.5, -3e-1,], point: (1.0, 2, 3),
            /* block /* nested */ */ mode: Indices([1, 2]), faps: {3: 120.0, 48: -8500},
            maybe: Some(4), params: ( sigma: 0.5, kind: Wendland ),
        )"#;
        let (demo, unknown) = read::<Demo>(text);
        let demo = demo.unwrap();
        assert!(unknown.is_empty());
        assert_eq!(demo.name, "a \"b\"\n");
        assert_eq!(demo.weights, [1.0, 2.5, -0.3]);
        assert_eq!(demo.point, (1.0, 2.0, 3.0));
        assert_eq!(demo.mode, Mode::Indices(vec![1, 2]));
        assert_eq!(demo.faps.get(&48), Some(&-8500.0));
        assert_eq!(demo.maybe, Some(4));
        assert_eq!(
            demo.params.unwrap().get_ron(),
            "( sigma: 0.5, kind: Wendland )"
        );
    }

    #[test]
    fn collects_every_unknown_field_with_a_suggestion() {
        let text = "(name: \"x\", wieghts: [], point: (0,0,0), mode: Off, faps: {}, maybe: None, colour: 3)";
        let (demo, unknown) = read::<Demo>(text);
        assert!(demo.is_ok());
        let names: Vec<(&str, Option<&str>)> = unknown
            .iter()
            .map(|u| (u.name.as_str(), u.suggestion()))
            .collect();
        assert_eq!(names, [("wieghts", Some("weights")), ("colour", None)]);
        assert_eq!(&text[unknown[0].span.clone()], "wieghts");
    }

    #[test]
    fn errors_point_at_the_value() {
        let text = "(name: \"x\", point: (0,0,0), mode: Radus(2), faps: {}, maybe: None)";
        let (demo, _) = read::<Demo>(text);
        let err = demo.unwrap_err();
        assert_eq!(
            err.message,
            "unknown variant `Radus`, expected one of `Radius`, `Indices`, `Off` (did you mean `Radius`?)"
        );
        assert_eq!(&text[err.span.unwrap()], "Radus");

        let text = "(name: 5, point: (0,0,0), mode: Off, faps: {}, maybe: None)";
        let err = read::<Demo>(text).0.unwrap_err();
        assert_eq!(err.message, "invalid type: integer `5`, expected a string");
        assert_eq!(&text[err.span.unwrap()], "5");

        let text = "(name: \"x\", point: (0,0,0), mode: Off, maybe: None)";
        let err = read::<Demo>(text).0.unwrap_err();
        assert_eq!(err.message, "missing field `faps`");
        assert_eq!(err.span.unwrap().start, 0);
    }

    #[test]
    fn syntax_errors_say_what_was_expected() {
        let err = parse("(a: 1 b: 2)").unwrap_err();
        assert_eq!(err.message, "expected `,` or `)`, found `b`");
        assert_eq!(err.span, Some(6..7));
        let err = parse("[1, 2").unwrap_err();
        assert_eq!(
            err.message,
            "expected `,` or `]`, found the end of the file"
        );
        let err = parse("\"open").unwrap_err();
        assert_eq!(
            err.message,
            "expected `\"` closing this string, found the end of the file"
        );
        assert_eq!(
            parse("(x: 1) trailing").unwrap_err().message,
            "expected the end of the file, found `trailing`"
        );
    }

    #[test]
    fn locates_paths() {
        let text = "(regions: [(name: \"a\", points: [(vertex: 7)])])";
        let root = parse(text).unwrap();
        let path = [
            Step::Field("regions"),
            Step::Index(0),
            Step::Field("points"),
            Step::Index(0),
            Step::Field("vertex"),
        ];
        assert_eq!(&text[root.locate(&path).span.clone()], "7");
        let missing = [
            Step::Field("regions"),
            Step::Index(0),
            Step::Field("deformer"),
        ];
        assert!(text[root.locate(&missing).span.clone()].starts_with("(name"));
    }

    #[test]
    fn parses_raw_strings_chars_and_specials() {
        let root =
            parse(r####"[r#"a "quoted" b"#, 'x', '\n', inf, -inf, NaN, 0x1F, 1_000]"####).unwrap();
        let NodeKind::List(items) = root.kind else {
            panic!()
        };
        assert_eq!(items[0].kind, NodeKind::Str("a \"quoted\" b".into()));
        assert_eq!(items[1].kind, NodeKind::Char('x'));
        assert_eq!(items[2].kind, NodeKind::Char('\n'));
        assert_eq!(items[3].kind, NodeKind::Float(f64::INFINITY));
        assert_eq!(items[4].kind, NodeKind::Float(f64::NEG_INFINITY));
        assert!(matches!(items[5].kind, NodeKind::Float(f) if f.is_nan()));
        assert_eq!(items[6].kind, NodeKind::Integer(31));
        assert_eq!(items[7].kind, NodeKind::Integer(1000));
    }
}
