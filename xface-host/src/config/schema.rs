//! The face config, schema version 1: what a face is made of and how it moves.
//!
//! A config is a RON file, e.g. `alice.face.ron`:
//!
//! ```ron
//! FaceConfig(
//!     schema: 1,
//!     name: "alice",
//!     meshes: [Mesh(source: File("alice.obj"), parts: [Part(name: "skin", role: Skin)])],
//!     fapu: Explicit((es0: 69, irisd0: 16, ens0: 51, mns0: 30, mw0: 50)),
//!     feature_points: [FeaturePoint(point: "2.1", part: "skin", vertex: 2395)],
//!     regions: [
//!         Region(
//!             name: "jaw", part: "skin", deformer: "raised-cosine",
//!             points: [
//!                 ZonePoint(point: "2.1", zone: Radius(40.0),
//!                     influences: [Influence(fap: 3, weight: 0.3)]),
//!             ],
//!         ),
//!     ],
//! )
//! ```
//!
//! **Invariants:** paths are relative to the config file's folder; vertex indices count the
//! vertices of their part in the order of the mesh file's `v` lines, from 0; FAP numbers are
//! 1-based (the `.fdp` format's 0-based `fap` attribute is converted at import and export).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

pub use xface_plugin_api::Falloff;

use crate::mpeg4::Fapu;

/// The schema version this build reads and writes.
pub const SCHEMA_VERSION: u32 = 1;

/// A face: its meshes and parts, FAPU, feature points, deformation regions, pivots, morph
/// targets and phoneme maps.
#[derive(Clone, PartialEq, Debug, Serialize, Deserialize)]
#[serde(rename = "FaceConfig")]
pub struct FaceConfig {
    /// Schema version; must be 1.
    pub schema: u32,
    /// A name for the face.
    pub name: String,
    /// The mesh files of the rest face.
    pub meshes: Vec<MeshConfig>,
    /// How the FAPU are obtained.
    pub fapu: FapuConfig,
    /// Whose reading of FAP units and directions to follow.
    #[serde(default)]
    pub fap_conventions: FapConventions,
    /// How long one unit of the meshes is, in millimetres (100 for a head in decimetres), so
    /// that distances can be given in mm; `None` gives them in mesh units and FAPU only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub millimetres_per_unit: Option<f64>,
    /// A deformer for every region, overriding each region's own (to switch a whole face for
    /// comparison).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub every_region: Option<DeformerChoice>,
    /// Named deformer choices for every region (`--preset rbf`), to compare deformers on the
    /// same face without editing it.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub presets: BTreeMap<String, DeformerChoice>,
    /// Where each MPEG-4 feature point is on the mesh.
    #[serde(default)]
    pub feature_points: Vec<FeaturePointConfig>,
    /// Groups of feature points deformed together by one deformer.
    #[serde(default)]
    pub regions: Vec<RegionConfig>,
    /// Rotation centres of the rigid parts.
    #[serde(default)]
    pub pivots: Pivots,
    /// Feature points that only the head's rigid motion moves (e.g. `"11.1"`, `"11.2"`): what
    /// `xface fit` fits the head's turn on, instead of the points and vertices no FAP moves.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub stable_points: Vec<String>,
    /// Shapes the keyframe blender can blend: visemes, expressions, modifiers.
    #[serde(default)]
    pub morph_targets: Vec<MorphTargetConfig>,
    /// Phoneme → viseme tables, per language and phoneme set.
    #[serde(default)]
    pub phoneme_maps: Vec<PhonemeMapConfig>,
    /// A camera hint (an `.fdp` file's global translation and rotation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub view: Option<ViewConfig>,
    /// The camera renders use; without one they frame the face from its bounds, from the
    /// front.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera: Option<CameraConfig>,
}

/// A perspective camera, in the face's units.
#[derive(Clone, PartialEq, Debug, Serialize, Deserialize)]
#[serde(rename = "Camera")]
pub struct CameraConfig {
    /// Where the camera is.
    pub eye: [f32; 3],
    /// The point it looks at (the image's centre); up is +y.
    pub target: [f32; 3],
    /// Vertical field of view in degrees.
    #[serde(default = "default_fov")]
    pub fov_degrees: f32,
}

fn default_fov() -> f32 {
    24.0
}

/// One mesh file and the roles of its parts.
#[derive(Clone, PartialEq, Debug, Serialize, Deserialize)]
#[serde(rename = "Mesh")]
pub struct MeshConfig {
    /// Where the geometry comes from.
    pub source: MeshSource,
    /// Shape parameters of a built-in mesh (default shape when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shape: Option<crate::builtin::HeadShape>,
    /// Roles of the file's parts (OBJ objects or groups), by name. Parts not listed are
    /// [`PartRole::Other`].
    #[serde(default)]
    pub parts: Vec<PartConfig>,
}

/// Where a mesh comes from.
#[derive(Clone, PartialEq, Eq, Debug, Serialize, Deserialize)]
pub enum MeshSource {
    /// A mesh file, relative to the config's folder. OBJ is read; other formats (the `.wrl`
    /// files an `.fdp` names) are reported as unsupported.
    File(String),
    /// A mesh the host generates: `Builtin("head")`, shaped by [`MeshConfig::shape`].
    Builtin(String),
}

/// The role of one part of a mesh.
#[derive(Clone, PartialEq, Eq, Debug, Serialize, Deserialize)]
#[serde(rename = "Part")]
pub struct PartConfig {
    /// The part's name: the OBJ object or group name (for an imported `.fdp`, the VRML
    /// submesh name such as `alice.wrl_3`).
    pub name: String,
    /// What the part is.
    pub role: PartRole,
    /// Its back faces are never seen — a skin seen only from outside, through no hole that
    /// shows its inside — so they are not drawn (a quarter to a half of a head's pixels on a
    /// software renderer). Taken only when its triangles face outward; a closed, outward part
    /// is drawn so without it.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub one_sided: bool,
}

/// What a part of the face is.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug, Serialize, Deserialize)]
pub enum PartRole {
    /// The deformable skin.
    Skin,
    /// The left eyeball (the face's own left, +x), rotated by FAPs 23, 25.
    LeftEye,
    /// The right eyeball, rotated by FAPs 24, 26.
    RightEye,
    /// Upper teeth, following the head.
    UpperTeeth,
    /// Lower teeth, following the jaw.
    LowerTeeth,
    /// The tongue.
    Tongue,
    /// Hair, following the head.
    Hair,
    /// Anything else.
    Other,
}

impl PartRole {
    /// Every role.
    pub const ALL: [PartRole; 8] = [
        PartRole::Skin,
        PartRole::LeftEye,
        PartRole::RightEye,
        PartRole::UpperTeeth,
        PartRole::LowerTeeth,
        PartRole::Tongue,
        PartRole::Hair,
        PartRole::Other,
    ];

    /// The role's name as written in a config.
    pub fn name(self) -> &'static str {
        match self {
            PartRole::Skin => "Skin",
            PartRole::LeftEye => "LeftEye",
            PartRole::RightEye => "RightEye",
            PartRole::UpperTeeth => "UpperTeeth",
            PartRole::LowerTeeth => "LowerTeeth",
            PartRole::Tongue => "Tongue",
            PartRole::Hair => "Hair",
            PartRole::Other => "Other",
        }
    }
}

/// Where the FAPU come from.
#[derive(Clone, PartialEq, Debug, Serialize, Deserialize)]
pub enum FapuConfig {
    /// Given distances (ES0, IRISD0, ENS0, MNS0, MW0 in mesh units).
    Explicit(Fapu),
    /// Computed from the feature points 3.1–3.6, 9.15, 2.2, 8.3 and 8.4 on the rest mesh.
    Computed,
}

/// How FAP values become feature-point motion.
#[derive(Clone, Copy, PartialEq, Eq, Debug, Default, Serialize, Deserialize)]
pub enum FapConventions {
    /// ISO/IEC 14496-2: each FAP's own unit and direction; rotational FAPs (eyeballs 23–26,
    /// head 48–50, tongue roll 47) and pupil dilation (29, 30) move no influence — the eyes and
    /// the head turn as rigid parts.
    #[default]
    Mpeg4,
    /// The original Xface, for faces tuned in XfaceEd (imported `.fdp` files): FAP 19 in MNS
    /// instead of IRISD, Xface's direction vectors (the upper eyelids also move forward, by
    /// half), and every FAP an influence names treated as a translation. Eyes and head still
    /// turn as rigid parts by the standard (Xface's own rotations are a known bug: angles read
    /// as degrees, axes swapped).
    Xface,
}

/// A deformer by name, with params.
#[derive(Clone, PartialEq, Debug, Serialize, Deserialize)]
#[serde(rename = "DeformerChoice")]
pub struct DeformerChoice {
    /// Registry name.
    pub name: String,
    /// Params as RON; `None` for the deformer's defaults.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub params: Option<Box<ron::value::RawValue>>,
}

/// A deformer or source named on a command line or in a task: `NAME` or `NAME:PARAMS`
/// (PARAMS in RON, e.g. `idle:(seed: 7)`), as the name and the params text: the one splitter,
/// behind [`DeformerChoice::parse`], `compare`'s contenders and a layer's source.
pub(crate) fn split_choice(spec: &str) -> (&str, Option<&str>) {
    match spec.split_once(':') {
        Some((name, params)) => (name.trim(), Some(params.trim())),
        None => (spec.trim(), None),
    }
}

impl DeformerChoice {
    /// A deformer by name, with params as RON text (`None` or blank: its defaults). The text is
    /// checked to be RON here; the deformer checks its fields when it binds.
    pub fn new(name: &str, params: Option<&str>) -> Result<DeformerChoice, ParamsSyntaxError> {
        let params = match params.map(str::trim).filter(|p| !p.is_empty()) {
            Some(text) => Some(
                ron::value::RawValue::from_boxed_ron(text.to_owned().into_boxed_str())
                    .map_err(|e| ParamsSyntaxError(e.to_string()))?,
            ),
            None => None,
        };
        Ok(DeformerChoice {
            name: name.trim().to_owned(),
            params,
        })
    }

    /// A choice written `NAME` or `NAME:(RON params)`, e.g. `rbf:(support: 1.5)`.
    pub fn parse(spec: &str) -> Result<DeformerChoice, ParamsSyntaxError> {
        let (name, params) = split_choice(spec);
        DeformerChoice::new(name, params)
    }

    /// The params as RON text, when given.
    pub(crate) fn params_text(&self) -> Option<&str> {
        self.params.as_ref().map(|p| p.get_ron())
    }

    /// `NAME`, or `NAME PARAMS` when there are params: a label for tables and plots.
    pub fn label(&self) -> String {
        match self.params_text() {
            Some(params) => [self.name.as_str(), params].join(" "),
            None => self.name.clone(),
        }
    }
}

/// Deformer params that are not RON.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the params are not valid RON: {0}")]
pub struct ParamsSyntaxError(pub String);

/// An MPEG-4 feature point placed on a vertex.
#[derive(Clone, PartialEq, Eq, Debug, Serialize, Deserialize)]
#[serde(rename = "FeaturePoint")]
pub struct FeaturePointConfig {
    /// `group.index`, e.g. `"2.1"`.
    pub point: String,
    /// The part the vertex belongs to. A point may be placed on several parts (2.1 on the
    /// skin and on the lower teeth).
    pub part: String,
    /// Vertex index within the part, in file order, from 0.
    pub vertex: u32,
}

/// Feature points deformed together by one deformer.
#[derive(Clone, PartialEq, Debug, Serialize, Deserialize)]
#[serde(rename = "Region")]
pub struct RegionConfig {
    /// A name, unique in the config.
    pub name: String,
    /// The part whose vertices the region moves.
    pub part: String,
    /// The deformer, by registry name: `raised-cosine`, `rbf`, `ffd` or a plugin's name.
    pub deformer: String,
    /// The deformer's parameters as RON, passed to it unparsed; `None` for its defaults.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub params: Option<Box<ron::value::RawValue>>,
    /// The feature points of the region, each with its zone of influence and FAP influences.
    pub points: Vec<ZonePoint>,
}

/// A feature point of a region: the vertices it may move and the FAPs that move it.
#[derive(Clone, PartialEq, Debug, Serialize, Deserialize)]
#[serde(rename = "ZonePoint")]
pub struct ZonePoint {
    /// The feature point, `group.index`; it must be placed on the region's part.
    pub point: String,
    /// Its zone of influence.
    pub zone: Zone,
    /// The FAPs that move it.
    #[serde(default)]
    pub influences: Vec<InfluenceConfig>,
}

/// A zone of influence: which vertices of the part a feature point moves.
#[derive(Clone, PartialEq, Debug, Serialize, Deserialize)]
pub enum Zone {
    /// These vertices (part indices in file order).
    Indices(#[serde(serialize_with = "one_line_list")] Vec<u32>),
    /// Every vertex within this Euclidean distance of the feature point, at rest.
    Radius(f32),
    /// Every vertex within this distance of the feature point along the mesh's edges.
    Geodesic(f32),
    /// Every vertex that this morph target (given as meshes) moves by at least this fraction
    /// of its largest motion on the part: `MovedBy("jawOpen", 0.1)` is the jaw.
    MovedBy(String, f32),
}

/// One FAP moving a feature point.
#[derive(Clone, PartialEq, Debug, Serialize, Deserialize)]
#[serde(rename = "Influence")]
pub struct InfluenceConfig {
    /// The FAP number, 3 to 68.
    pub fap: u32,
    /// Weight: the feature point moves by `2·weight·FAP·FAPU` along the FAP's direction.
    pub weight: f32,
    /// How the distance from the feature point is measured for the falloff.
    #[serde(default)]
    pub falloff: Falloff,
}

/// Rotation centres in the face frame, in mesh units.
#[derive(Clone, PartialEq, Debug, Default, Serialize, Deserialize)]
#[serde(rename = "Pivots")]
pub struct Pivots {
    /// Centre of the left eyeball.
    #[serde(default)]
    pub left_eye: Option<[f32; 3]>,
    /// Centre of the right eyeball.
    #[serde(default)]
    pub right_eye: Option<[f32; 3]>,
    /// The jaw's hinge.
    #[serde(default)]
    pub jaw: Option<[f32; 3]>,
    /// Centre of head rotation (feature point 7.1, the top of the spine).
    #[serde(default)]
    pub head: Option<[f32; 3]>,
}

/// A shape the keyframe blender can blend toward.
#[derive(Clone, PartialEq, Debug, Serialize, Deserialize)]
#[serde(rename = "MorphTarget")]
pub struct MorphTargetConfig {
    /// Name, e.g. `aah` or `SmileClosed`; unique in the config.
    pub name: String,
    /// Its channel.
    pub category: MorphCategory,
    /// Its shape.
    pub source: MorphSource,
}

/// The channel a morph target belongs to (Xface's entity categories).
#[derive(Clone, Copy, PartialEq, Eq, Debug, Serialize, Deserialize)]
pub enum MorphCategory {
    /// Mouth shapes for speech.
    Viseme,
    /// Facial expressions (and `Rest`).
    Expression,
    /// Eye and head modifiers: blink, look left/right/up/down.
    Modifier,
}

/// Where a morph target's shape comes from.
#[derive(Clone, PartialEq, Debug, Serialize, Deserialize)]
pub enum MorphSource {
    /// Mesh files with the same topology as the rest meshes, in the same order.
    Meshes(Vec<String>),
    /// A pose given as FAP values (FAP number → value in its FAP unit), deformed by the
    /// regions like any FAP frame.
    Faps(BTreeMap<u32, f32>),
}

/// A phoneme → viseme table.
#[derive(Clone, PartialEq, Eq, Debug, Serialize, Deserialize)]
#[serde(rename = "PhonemeMap")]
pub struct PhonemeMapConfig {
    /// Language, e.g. `english`.
    pub language: String,
    /// Phoneme set the symbols come from, e.g. `festival`, `sapi`, `mbrola-it`.
    pub phoneme_set: String,
    /// Phoneme symbol → name of a viseme morph target.
    pub visemes: BTreeMap<String, String>,
}

/// The camera an `.fdp` file suggests.
#[derive(Clone, PartialEq, Debug, Serialize, Deserialize)]
#[serde(rename = "View")]
pub struct ViewConfig {
    /// Global translation.
    pub translation: [f32; 3],
    /// Rotation axis.
    pub rotation_axis: [f32; 3],
    /// Rotation angle in radians.
    pub rotation_angle: f32,
}

/// Writes a list of numbers on one line (`[1, 2, 3]`), so a zone of hundreds of indices takes
/// one line of a config rather than hundreds.
fn one_line_list<S: serde::Serializer>(values: &[u32], serializer: S) -> Result<S::Ok, S::Error> {
    let text: Vec<String> = values.iter().map(ToString::to_string).collect();
    let raw =
        ron::value::RawValue::from_boxed_ron(format!("[{}]", text.join(", ")).into_boxed_str())
            .map_err(serde::ser::Error::custom)?;
    raw.serialize(serializer)
}
