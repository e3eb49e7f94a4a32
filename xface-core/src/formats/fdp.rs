//! Xface's face definition files (`.fdp`, XML written by XfaceEd).
//!
//! The model keeps every element the format has, in file order. It keeps the file's own
//! conventions too: `fap` attributes are 0-based FAP indices (`fap="2"` is FAP 3, `open_jaw`)
//! and eye pivots are the negated eye centres; conversion to the face config happens in
//! `xface_host::config::fdp`.
//!
//! Where the reader is stricter than Xface's: an unknown element, a missing required attribute
//! (Xface dereferences null), an unknown influence type (Xface drops it silently) or a number
//! that does not parse (Xface's `atof` gives 0) is an error at its line and column. Index lists
//! are split on any whitespace (Xface splits on spaces only).

use std::fmt;
use std::io;
use std::path::Path;

use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, BytesText, Event};

use crate::diag::{Location, SyntaxError, quoted};

/// An `.fdp` file.
#[derive(Clone, PartialEq, Debug)]
pub struct FdpFile {
    /// `<file version>`; Xface requires `0.2`.
    pub version: String,
    /// `<fapu>`: FAPU distances, each optional.
    pub fapu: FdpFapu,
    /// `<translation x y z>`.
    pub translation: Option<[f32; 3]>,
    /// `<rotation axis_x axis_y axis_z axis_angle>`.
    pub rotation: Option<FdpRotation>,
    /// `<source><entity>…`: the rest face and the morph targets.
    pub entities: Vec<FdpEntity>,
    /// `<fdp>` items: feature points with their zones and influences.
    pub items: Vec<FdpItem>,
}

/// `<fapu ES0 IRISD0 ENS0 MNS0 MW0>` as written (distances, not divided by 1024).
#[derive(Clone, Copy, PartialEq, Debug, Default)]
pub struct FdpFapu {
    /// ES0.
    pub es0: Option<f32>,
    /// IRISD0.
    pub irisd0: Option<f32>,
    /// ENS0.
    pub ens0: Option<f32>,
    /// MNS0.
    pub mns0: Option<f32>,
    /// MW0.
    pub mw0: Option<f32>,
}

/// `<rotation>`: an axis and an angle in radians.
#[derive(Clone, Copy, PartialEq, Debug)]
pub struct FdpRotation {
    /// Axis.
    pub axis: [f32; 3],
    /// Angle in radians.
    pub angle: f32,
}

/// `<entity alias category>`.
#[derive(Clone, PartialEq, Debug)]
pub struct FdpEntity {
    /// Name, e.g. `Rest`, `aah`, `BlinkEyes`.
    pub alias: String,
    /// Category.
    pub category: FdpCategory,
    /// `<mesh>` children.
    pub meshes: Vec<FdpMesh>,
    /// `<bind>` children (meaningful in the `Rest` entity).
    pub binds: Vec<FdpBind>,
}

/// Entity categories.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum FdpCategory {
    /// `Expression`.
    Expression,
    /// `Modifier`.
    Modifier,
    /// `Viseme`.
    Viseme,
}

impl FdpCategory {
    const NAMES: [(&'static str, FdpCategory); 3] = [
        ("Expression", FdpCategory::Expression),
        ("Modifier", FdpCategory::Modifier),
        ("Viseme", FdpCategory::Viseme),
    ];

    fn name(self) -> &'static str {
        Self::NAMES
            .iter()
            .find(|(_, c)| *c == self)
            .map_or("", |(n, _)| n)
    }
}

/// `<mesh file format path>`.
#[derive(Clone, PartialEq, Eq, Debug)]
pub struct FdpMesh {
    /// File name.
    pub file: String,
    /// `format`, which Xface ignores (the extension decides).
    pub format: Option<String>,
    /// `path`, a folder prefix relative to the `.fdp` file.
    pub path: Option<String>,
}

/// `<bind submesh item pivotX pivotY pivotZ>`.
#[derive(Clone, PartialEq, Debug)]
pub struct FdpBind {
    /// Submesh name, e.g. `alice.wrl_1`.
    pub submesh: String,
    /// What the submesh is.
    pub item: BindItem,
    /// Pivot (the negated eye centre), for eyes.
    pub pivot: Option<[f32; 3]>,
}

/// Values of `bind@item`.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum BindItem {
    /// `Hair`.
    Hair,
    /// `LeftEye`.
    LeftEye,
    /// `RightEye`.
    RightEye,
    /// `LowerTeeth`.
    LowerTeeth,
    /// `UpperTeeth`.
    UpperTeeth,
    /// `Tongue`.
    Tongue,
    /// `None`.
    None,
}

impl BindItem {
    const NAMES: [(&'static str, BindItem); 7] = [
        ("Hair", BindItem::Hair),
        ("LeftEye", BindItem::LeftEye),
        ("RightEye", BindItem::RightEye),
        ("LowerTeeth", BindItem::LowerTeeth),
        ("UpperTeeth", BindItem::UpperTeeth),
        ("Tongue", BindItem::Tongue),
        ("None", BindItem::None),
    ];

    /// The name as written.
    pub fn name(self) -> &'static str {
        Self::NAMES
            .iter()
            .find(|(_, b)| *b == self)
            .map_or("", |(n, _)| n)
    }
}

/// `<fdp name index affects>`: a feature point, its zone of influence, its influences.
#[derive(Clone, PartialEq, Debug)]
pub struct FdpItem {
    /// Feature point, e.g. `2.1`.
    pub name: String,
    /// Control vertex (0-based, in the submesh).
    pub index: u32,
    /// Submesh name.
    pub affects: String,
    /// `<indices>`: the zone of influence, sorted and without duplicates (Xface keeps a set).
    pub indices: Vec<u32>,
    /// `<influence>` children.
    pub influences: Vec<FdpInfluence>,
}

/// `<influence weight fap type>`.
#[derive(Clone, Copy, PartialEq, Debug)]
pub struct FdpInfluence {
    /// Weight.
    pub weight: f32,
    /// 0-based FAP index, as in the file (`fap="2"` is FAP 3).
    pub fap_index: u32,
    /// Falloff type.
    pub kind: InfluenceKind,
}

/// `influence@type`.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum InfluenceKind {
    /// `RaisedCosInfluenceSph`: Euclidean distance.
    Spherical,
    /// `RaisedCosInfluenceWaveX`: distance along x.
    WaveX,
    /// `RaisedCosInfluenceWaveY`: distance along y.
    WaveY,
    /// `RaisedCosInfluenceWaveZ`: distance along z.
    WaveZ,
}

impl InfluenceKind {
    const NAMES: [(&'static str, InfluenceKind); 4] = [
        ("RaisedCosInfluenceSph", InfluenceKind::Spherical),
        ("RaisedCosInfluenceWaveX", InfluenceKind::WaveX),
        ("RaisedCosInfluenceWaveY", InfluenceKind::WaveY),
        ("RaisedCosInfluenceWaveZ", InfluenceKind::WaveZ),
    ];

    /// The type name as written.
    pub fn name(self) -> &'static str {
        Self::NAMES
            .iter()
            .find(|(_, k)| *k == self)
            .map_or("", |(n, _)| n)
    }
}

/// Why an `.fdp` file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum FdpError {
    /// The file could not be read or written.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The cause.
        source: io::Error,
    },
    /// The text is not well-formed XML.
    #[error("{location}: {message}")]
    Xml {
        /// Where.
        location: Location,
        /// The XML parser's complaint.
        message: String,
    },
    /// The XML is well-formed but not a valid `.fdp`.
    #[error(transparent)]
    Syntax(#[from] SyntaxError),
}

/// Reads an `.fdp` file.
pub fn read_fdp_file(path: &Path) -> Result<FdpFile, FdpError> {
    let file = path.display().to_string();
    let text = crate::files::read_input_text(path).map_err(|source| FdpError::Io {
        file: file.clone(),
        source,
    })?;
    read_fdp(&text, &file)
}

/// Reads `.fdp` text; `file` names it in messages.
pub fn read_fdp(text: &str, file: &str) -> Result<FdpFile, FdpError> {
    // A DOCTYPE (Xerces validated against one when given) is allowed; entity declarations,
    // which no XfaceEd file has and which can expand without bound, are not.
    if let Some(offset) = text.find("<!ENTITY") {
        return Err(SyntaxError::new(
            Location::of_offset(file, text, offset),
            "no entity declarations (an .fdp needs none)",
            "<!ENTITY",
        )
        .into());
    }
    let options = roxmltree::ParsingOptions {
        allow_dtd: true,
        ..Default::default()
    };
    let doc = roxmltree::Document::parse_with_options(text, options).map_err(|e| {
        let pos = e.pos();
        let message = e.to_string();
        // roxmltree appends " at row:col", which the location already says.
        let message = message
            .strip_suffix(&format!(" at {pos}"))
            .unwrap_or(&message)
            .to_owned();
        FdpError::Xml {
            location: Location::new(file, pos.row as usize, pos.col as usize),
            message,
        }
    })?;
    crate::diag::check_xml_depth(&doc, file, text)?;
    let reader = Reader { text, file };
    reader.document(doc.root_element())
}

type Node<'a, 'i> = roxmltree::Node<'a, 'i>;

struct Reader<'t> {
    text: &'t str,
    file: &'t str,
}

impl Reader<'_> {
    fn location(&self, offset: usize) -> Location {
        Location::of_offset(self.file, self.text, offset)
    }

    fn error(
        &self,
        offset: usize,
        expected: impl Into<String>,
        found: impl Into<String>,
    ) -> FdpError {
        SyntaxError::new(self.location(offset), expected, found).into()
    }

    /// The element children of `node`, each of which must be one of `allowed`.
    fn children<'a, 'i>(
        &self,
        node: Node<'a, 'i>,
        allowed: &[&str],
    ) -> Result<Vec<Node<'a, 'i>>, FdpError> {
        let elements: Vec<Node> = node.children().filter(Node::is_element).collect();
        if let Some(bad) = elements
            .iter()
            .find(|e| !allowed.contains(&e.tag_name().name()))
        {
            let names: Vec<String> = allowed.iter().map(|a| format!("<{a}>")).collect();
            let expected = format!("{} inside <{}>", names.join(", "), node.tag_name().name());
            return Err(self.error(
                bad.range().start,
                expected,
                format!("<{}>", bad.tag_name().name()),
            ));
        }
        Ok(elements)
    }

    fn required<'n>(&self, node: Node<'n, '_>, name: &str) -> Result<&'n str, FdpError> {
        node.attribute(name).ok_or_else(|| {
            let expected = format!("attribute `{name}` on <{}>", node.tag_name().name());
            self.error(node.range().start, expected, "none")
        })
    }

    fn value_offset(&self, node: Node, name: &str) -> usize {
        node.attribute_node(name)
            .map_or(node.range().start, |a| a.range_value().start)
    }

    fn number(&self, node: Node, name: &str) -> Result<Option<f32>, FdpError> {
        let Some(text) = node.attribute(name) else {
            return Ok(None);
        };
        match text.trim().parse::<f32>() {
            Ok(v) if v.is_finite() => Ok(Some(v)),
            _ => Err(self.error(
                self.value_offset(node, name),
                format!("a number for `{name}`"),
                quoted(text),
            )),
        }
    }

    fn required_number(&self, node: Node, name: &str) -> Result<f32, FdpError> {
        self.required(node, name)?;
        Ok(self.number(node, name)?.unwrap_or_default())
    }

    fn whole(&self, node: Node, name: &str, max: u32) -> Result<u32, FdpError> {
        let text = self.required(node, name)?;
        match text.trim().parse::<u32>() {
            Ok(v) if v <= max => Ok(v),
            _ => Err(self.error(
                self.value_offset(node, name),
                format!("a whole number 0 to {max} for `{name}`"),
                quoted(text),
            )),
        }
    }

    fn choice<T: Copy>(&self, node: Node, name: &str, names: &[(&str, T)]) -> Result<T, FdpError> {
        let text = self.required(node, name)?;
        match names.iter().find(|(n, _)| *n == text) {
            Some((_, value)) => Ok(*value),
            None => {
                let list: Vec<String> = names.iter().map(|(n, _)| format!("`{n}`")).collect();
                let expected = format!("`{name}` one of {}", list.join(", "));
                Err(self.error(self.value_offset(node, name), expected, quoted(text)))
            }
        }
    }

    fn document(&self, root: Node) -> Result<FdpFile, FdpError> {
        let children = self.children(root, &["head", "source", "fdp"])?;
        let one = |name: &str| -> Result<Node, FdpError> {
            let found: Vec<&Node> = children
                .iter()
                .filter(|c| c.tag_name().name() == name)
                .collect();
            match found.as_slice() {
                [single] => Ok(**single),
                [] => Err(self.error(root.range().start, format!("one <{name}> element"), "none")),
                [_, second, ..] => Err(self.error(
                    second.range().start,
                    format!("one <{name}> element"),
                    "a second one",
                )),
            }
        };
        let head = one("head")?;
        let source = one("source")?;
        let (version, fapu, translation, rotation) = self.head(head)?;
        let entities = self
            .children(source, &["entity"])?
            .into_iter()
            .map(|e| self.entity(e))
            .collect::<Result<_, _>>()?;
        let items = children
            .iter()
            .filter(|c| c.tag_name().name() == "fdp")
            .map(|item| self.item(*item))
            .collect::<Result<_, _>>()?;
        Ok(FdpFile {
            version,
            fapu,
            translation,
            rotation,
            entities,
            items,
        })
    }

    #[allow(clippy::type_complexity)]
    fn head(
        &self,
        head: Node,
    ) -> Result<(String, FdpFapu, Option<[f32; 3]>, Option<FdpRotation>), FdpError> {
        let mut version = None;
        let mut fapu = FdpFapu::default();
        let (mut translation, mut rotation) = (None, None);
        for child in self.children(head, &["file", "fapu", "translation", "rotation"])? {
            match child.tag_name().name() {
                "file" => {
                    let v = self.required(child, "version")?;
                    if v != "0.2" {
                        let offset = self.value_offset(child, "version");
                        return Err(self.error(
                            offset,
                            "`version` \"0.2\" (the only version Xface reads)",
                            quoted(v),
                        ));
                    }
                    version = Some(v.to_owned());
                }
                "fapu" => {
                    fapu = FdpFapu {
                        es0: self.number(child, "ES0")?,
                        irisd0: self.number(child, "IRISD0")?,
                        ens0: self.number(child, "ENS0")?,
                        mns0: self.number(child, "MNS0")?,
                        mw0: self.number(child, "MW0")?,
                    }
                }
                "translation" => {
                    let mut t = [0.0; 3];
                    for (slot, name) in t.iter_mut().zip(["x", "y", "z"]) {
                        *slot = self.required_number(child, name)?;
                    }
                    translation = Some(t);
                }
                _ => {
                    let mut axis = [0.0; 3];
                    for (slot, name) in axis.iter_mut().zip(["axis_x", "axis_y", "axis_z"]) {
                        *slot = self.required_number(child, name)?;
                    }
                    rotation = Some(FdpRotation {
                        axis,
                        angle: self.required_number(child, "axis_angle")?,
                    });
                }
            }
        }
        let version = version.ok_or_else(|| {
            self.error(
                head.range().start,
                "a <file version=\"0.2\"/> element in <head>",
                "none",
            )
        })?;
        Ok((version, fapu, translation, rotation))
    }

    fn entity(&self, entity: Node) -> Result<FdpEntity, FdpError> {
        let alias = self.required(entity, "alias")?.to_owned();
        let category = self.choice(entity, "category", &FdpCategory::NAMES)?;
        let (mut meshes, mut binds) = (Vec::new(), Vec::new());
        for child in self.children(entity, &["mesh", "bind"])? {
            if child.tag_name().name() == "mesh" {
                meshes.push(FdpMesh {
                    file: self.required(child, "file")?.to_owned(),
                    format: child.attribute("format").map(str::to_owned),
                    path: child.attribute("path").map(str::to_owned),
                });
            } else {
                let submesh = self.required(child, "submesh")?.to_owned();
                let item = self.choice(child, "item", &BindItem::NAMES)?;
                let pivot = match [
                    self.number(child, "pivotX")?,
                    self.number(child, "pivotY")?,
                    self.number(child, "pivotZ")?,
                ] {
                    [Some(x), Some(y), Some(z)] => Some([x, y, z]),
                    [None, None, None] => None,
                    _ => {
                        let expected = "all of `pivotX`, `pivotY`, `pivotZ` or none";
                        return Err(self.error(child.range().start, expected, "some of them"));
                    }
                };
                binds.push(FdpBind {
                    submesh,
                    item,
                    pivot,
                });
            }
        }
        Ok(FdpEntity {
            alias,
            category,
            meshes,
            binds,
        })
    }

    fn item(&self, item: Node) -> Result<FdpItem, FdpError> {
        let name = self.required(item, "name")?.to_owned();
        let index = self.whole(item, "index", u32::MAX)?;
        let affects = self.required(item, "affects")?.to_owned();
        let mut indices = Vec::new();
        let mut influences = Vec::new();
        let mut seen_indices = false;
        for child in self.children(item, &["indices", "influence"])? {
            if child.tag_name().name() == "indices" {
                if seen_indices {
                    return Err(self.error(
                        child.range().start,
                        "one <indices> element per <fdp>",
                        "a second one",
                    ));
                }
                seen_indices = true;
                indices = self.indices(child)?;
            } else {
                influences.push(FdpInfluence {
                    weight: self.required_number(child, "weight")?,
                    fap_index: self.whole(child, "fap", 67)?,
                    kind: self.choice(child, "type", &InfluenceKind::NAMES)?,
                });
            }
        }
        indices.sort_unstable();
        indices.dedup();
        Ok(FdpItem {
            name,
            index,
            affects,
            indices,
            influences,
        })
    }

    fn indices(&self, node: Node) -> Result<Vec<u32>, FdpError> {
        let mut indices = Vec::new();
        for text_node in node.children().filter(Node::is_text) {
            let text = text_node.text().unwrap_or("");
            let start = text_node.range().start;
            for word in crate::diag::words(text) {
                let value = word.text.parse::<u32>().map_err(|_| {
                    self.error(
                        start + word.offset,
                        "a vertex index (a whole number, 0 or more)",
                        quoted(word.text),
                    )
                })?;
                indices.push(value);
            }
        }
        Ok(indices)
    }
}

/// Writes an `.fdp` file in XfaceEd's layout.
pub fn write_fdp(fdp: &FdpFile) -> String {
    let mut xml = quick_xml::Writer::new_with_indent(Vec::new(), b' ', 2);
    let mut put = |event: Event| {
        // Writing into a Vec cannot fail.
        let _ = xml.write_event(event);
    };
    put(Event::Decl(BytesDecl::new(
        "1.0",
        Some("UTF-8"),
        Some("no"),
    )));
    put(Event::Start(BytesStart::new("xfdp")));
    put(Event::Comment(BytesText::new(
        "XFaceEd generated MPEG-4 FDP specification file",
    )));
    put(Event::Start(BytesStart::new("head")));
    put(Event::Empty(
        BytesStart::new("file").with_attributes([("version", fdp.version.as_str())]),
    ));
    let f = &fdp.fapu;
    let fapu: Vec<(&str, String)> = [
        ("ENS0", f.ens0),
        ("ES0", f.es0),
        ("IRISD0", f.irisd0),
        ("MNS0", f.mns0),
        ("MW0", f.mw0),
    ]
    .into_iter()
    .filter_map(|(name, value)| Some((name, number(value?))))
    .collect();
    put(Event::Empty(element("fapu", &fapu)));
    if let Some([x, y, z]) = fdp.translation {
        put(Event::Empty(element(
            "translation",
            &[("x", number(x)), ("y", number(y)), ("z", number(z))],
        )));
    }
    if let Some(r) = fdp.rotation {
        let attributes = [
            ("axis_angle", number(r.angle)),
            ("axis_x", number(r.axis[0])),
            ("axis_y", number(r.axis[1])),
            ("axis_z", number(r.axis[2])),
        ];
        put(Event::Empty(element("rotation", &attributes)));
    }
    put(Event::End(BytesEnd::new("head")));
    put(Event::Start(BytesStart::new("source")));
    for entity in &fdp.entities {
        let attributes = [
            ("alias", entity.alias.clone()),
            ("category", entity.category.name().to_owned()),
        ];
        put(Event::Start(element("entity", &attributes)));
        for mesh in &entity.meshes {
            let mut attributes = vec![("file", mesh.file.clone())];
            attributes.extend(mesh.format.clone().map(|f| ("format", f)));
            attributes.extend(mesh.path.clone().map(|p| ("path", p)));
            put(Event::Empty(element("mesh", &attributes)));
        }
        for bind in &entity.binds {
            let mut attributes = vec![("item", bind.item.name().to_owned())];
            if let Some([x, y, z]) = bind.pivot {
                attributes.extend([
                    ("pivotX", number(x)),
                    ("pivotY", number(y)),
                    ("pivotZ", number(z)),
                ]);
            }
            attributes.push(("submesh", bind.submesh.clone()));
            put(Event::Empty(element("bind", &attributes)));
        }
        put(Event::End(BytesEnd::new("entity")));
    }
    put(Event::End(BytesEnd::new("source")));
    for item in &fdp.items {
        let attributes = [
            ("affects", item.affects.clone()),
            ("index", item.index.to_string()),
            ("name", item.name.clone()),
        ];
        put(Event::Start(element("fdp", &attributes)));
        let indices: String = item.indices.iter().map(|i| format!("{i} ")).collect();
        put(Event::Start(BytesStart::new("indices")));
        put(Event::Text(BytesText::new(&indices)));
        put(Event::End(BytesEnd::new("indices")));
        for influence in &item.influences {
            let attributes = [
                ("fap", influence.fap_index.to_string()),
                ("type", influence.kind.name().to_owned()),
                ("weight", number(influence.weight)),
            ];
            put(Event::Empty(element("influence", &attributes)));
        }
        put(Event::End(BytesEnd::new("fdp")));
    }
    put(Event::End(BytesEnd::new("xfdp")));
    let mut text = String::from_utf8(xml.into_inner()).unwrap_or_default();
    text.push('\n');
    text
}

fn element<'a>(name: &'a str, attributes: &'a [(&'a str, String)]) -> BytesStart<'a> {
    BytesStart::new(name).with_attributes(attributes.iter().map(|(k, v)| (*k, v.as_str())))
}

/// A number as Xface writes it: shortest form, no `-0`.
fn number(value: f32) -> String {
    format!("{}", value + 0.0)
}

impl fmt::Display for FdpCategory {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = r#"<?xml version="1.0"?>
<xfdp>
  <head>
    <file version="0.2"/>
    <fapu ENS0="51" ES0="69" IRISD0="16" MNS0="30" MW0="50"/>
    <rotation axis_angle="0.5" axis_x="1" axis_y="0" axis_z="0"/>
  </head>
  <source>
    <entity alias="Rest" category="Expression">
      <mesh file="face.wrl" format="wrl"/>
      <bind item="LeftEye" pivotX="-33.8" pivotY="-33.2" pivotZ="-28.8" submesh="face.wrl_1"/>
    </entity>
  </source>
  <fdp affects="face.wrl_0" index="5" name="2.1">
    <indices>9 3	5
 3 </indices>
    <influence fap="2" type="RaisedCosInfluenceSph" weight="0.3"/>
  </fdp>
</xfdp>
"#;

    #[test]
    fn reads_every_element() {
        let fdp = read_fdp(SMALL, "t.fdp").unwrap();
        assert_eq!(fdp.fapu.mw0, Some(50.0));
        assert_eq!(
            fdp.rotation,
            Some(FdpRotation {
                axis: [1.0, 0.0, 0.0],
                angle: 0.5
            })
        );
        assert_eq!(fdp.translation, None);
        assert_eq!(fdp.entities[0].binds[0].pivot, Some([-33.8, -33.2, -28.8]));
        let item = &fdp.items[0];
        assert_eq!(
            item.indices,
            [3, 5, 9],
            "split on any whitespace, sorted, deduplicated"
        );
        assert_eq!(
            item.influences[0],
            FdpInfluence {
                weight: 0.3,
                fap_index: 2,
                kind: InfluenceKind::Spherical
            }
        );
    }

    #[test]
    fn writes_what_it_reads() {
        let fdp = read_fdp(SMALL, "t.fdp").unwrap();
        let written = write_fdp(&fdp);
        assert_eq!(read_fdp(&written, "out.fdp").unwrap(), fdp);
        assert!(
            written.contains(r#"<fapu ENS0="51" ES0="69" IRISD0="16" MNS0="30" MW0="50"/>"#),
            "{written}"
        );
        assert!(written.contains("<indices>3 5 9 </indices>"), "{written}");
    }

    #[test]
    fn errors_are_located() {
        let err = |text: &str| read_fdp(text, "t.fdp").unwrap_err().to_string();
        let bad_type = SMALL.replace("RaisedCosInfluenceSph", "RaisedCosInfluenceCube");
        assert_eq!(
            err(&bad_type),
            "t.fdp:17:30: expected `type` one of `RaisedCosInfluenceSph`, `RaisedCosInfluenceWaveX`, `RaisedCosInfluenceWaveY`, `RaisedCosInfluenceWaveZ`, found `RaisedCosInfluenceCube`"
        );
        let no_weight = SMALL.replace(r#" weight="0.3""#, "");
        assert_eq!(
            err(&no_weight),
            "t.fdp:17:5: expected attribute `weight` on <influence>, found none"
        );
        let bad_index = SMALL.replace("9 3", "9 x3");
        assert_eq!(
            err(&bad_index),
            "t.fdp:15:16: expected a vertex index (a whole number, 0 or more), found `x3`"
        );
        let typo = SMALL.replace("<influence ", "<influnce ");
        assert_eq!(
            err(&typo),
            "t.fdp:17:5: expected <indices>, <influence> inside <fdp>, found <influnce>"
        );
        let version = SMALL.replace(r#"version="0.2""#, r#"version="0.3""#);
        assert_eq!(
            err(&version),
            "t.fdp:4:20: expected `version` \"0.2\" (the only version Xface reads), found `0.3`"
        );
        let broken = SMALL.replace("</source>", "");
        assert_eq!(
            err(&broken),
            "t.fdp:19:1: expected 'source' tag, not 'xfdp'"
        );
    }
}
