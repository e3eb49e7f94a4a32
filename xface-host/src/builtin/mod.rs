//! Faces the project generates, so that a newcomer needs no download: `Builtin("head")` in a
//! face config.
//!
//! **Invariant:** generation is deterministic — the same name and shape give the same vertices,
//! in the same order, every time and on every machine (no randomness but a seeded PRNG of our
//! own), so feature points can be given as vertex indices.

mod head;
mod makehuman;
mod parts;

use serde::{Deserialize, Serialize};

pub use head::head;
pub use makehuman::makehuman_head;

use xface_plugin_api::Vec3;

use crate::mesh::Mesh;
use crate::mpeg4::FeaturePointId;

/// The config of the default face, the MakeHuman head (`configs/makehuman-head.face.ron`),
/// built into the binary: the face every command uses when given none.
pub const HEAD_CONFIG: &str = include_str!("../../../configs/makehuman-head.face.ron");
/// The name [`HEAD_CONFIG`] goes by in messages.
pub(crate) const HEAD_CONFIG_NAME: &str = "configs/makehuman-head.face.ron";

/// The faces the binary carries, by the name `--face builtin:NAME` gives them: name, config
/// file (as messages name it), config text. The first is the default.
pub const FACES: [(&str, &str, &str); 2] = [
    ("makehuman", HEAD_CONFIG_NAME, HEAD_CONFIG),
    (
        "procedural",
        "configs/procedural-head.face.ron",
        include_str!("../../../configs/procedural-head.face.ron"),
    ),
];

/// The face the binary carries that a face argument means (its config file's name and text):
/// the default for none, the one named for `builtin:NAME`; `None` for a file.
pub fn carried(
    face: Option<&std::path::Path>,
) -> Option<Result<(&'static str, &'static str), UnknownBuiltin>> {
    match face {
        None => Some(Ok((HEAD_CONFIG_NAME, HEAD_CONFIG))),
        Some(path) => path.to_str().and_then(carried_face),
    }
}

/// What a face argument starts with to name a face the binary carries.
pub(crate) const FACE_PREFIX: &str = "builtin:";

/// The face the binary carries that `face` (`builtin:NAME`) names: its config file's name and
/// text; `None` when `face` does not start with `builtin:`, an error naming the faces there
/// are when NAME is none of them.
pub(crate) fn carried_face(
    face: &str,
) -> Option<Result<(&'static str, &'static str), UnknownBuiltin>> {
    let name = face.strip_prefix(FACE_PREFIX)?;
    Some(
        FACES
            .iter()
            .find(|(known, ..)| *known == name)
            .map(|&(_, file, text)| (file, text))
            .ok_or_else(|| UnknownBuiltin::face(name)),
    )
}

/// The built-in meshes.
pub(crate) const BUILTINS: [&str; 2] = ["makehuman-head", "head"];

/// Shape parameters of the built-in head.
#[derive(Clone, Copy, PartialEq, Debug, Serialize, Deserialize)]
#[serde(rename = "HeadShape", default, deny_unknown_fields)]
pub struct HeadShape {
    /// Width of the head relative to the default (1.0), 0.8 to 1.2.
    pub width: f32,
    /// Varies the sizes of the features a little (0: the default head).
    pub seed: u64,
}

impl Default for HeadShape {
    fn default() -> Self {
        HeadShape {
            width: 1.0,
            seed: 0,
        }
    }
}

/// A feature point placed by construction on a vertex of a part.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub struct PlacedPoint {
    /// The point.
    pub point: FeaturePointId,
    /// The part's name.
    pub part: &'static str,
    /// The vertex, counted within the part.
    pub vertex: u32,
}

/// A generated mesh and the feature points its construction places.
#[derive(Clone, Debug)]
pub struct BuiltinMesh {
    /// The mesh, parts in order, each part's vertices a block of the mesh's.
    pub mesh: Mesh,
    /// The feature points.
    pub feature_points: Vec<PlacedPoint>,
    /// Centres of the left and right eyeballs.
    pub eye_centres: [Vec3; 2],
    /// The eye slits' vertices in pairs (upper lid, lower lid): the same point of the lid's
    /// edge before the eye was opened, so a closed lid brings the two together.
    pub lid_pairs: Vec<(u32, u32)>,
    /// The upper lids, left then right: the skin vertices opening the eye lifted and the
    /// rolled-in strips behind their edges — the zones of feature points 3.1 and 3.2 (skin
    /// vertices, counted as in the skin part).
    pub upper_lids: [Vec<u32>; 2],
    /// The mouth slit's vertices in pairs (upper lip, lower lip), together at rest.
    pub lip_pairs: Vec<(u32, u32)>,
    /// Centre of head rotation (feature point 7.1, the top of the spine, inside the head).
    pub head_pivot: Vec3,
}

/// A name that is no built-in mesh, or no built-in face.
#[derive(Clone, PartialEq, Eq, Debug, thiserror::Error)]
#[error("unknown built-in {what} `{name}`; the built-in {what}s are: {known}")]
pub struct UnknownBuiltin {
    /// `mesh` or `face`.
    pub what: &'static str,
    /// The name given.
    pub name: String,
    /// The names there are.
    pub known: String,
}

impl UnknownBuiltin {
    fn mesh(name: &str) -> UnknownBuiltin {
        UnknownBuiltin {
            what: "mesh",
            name: name.to_owned(),
            known: BUILTINS.join(", "),
        }
    }

    fn face(name: &str) -> UnknownBuiltin {
        let known: Vec<String> = FACES
            .iter()
            .map(|(name, ..)| format!("{FACE_PREFIX}{name}"))
            .collect();
        UnknownBuiltin {
            what: "face",
            name: format!("{FACE_PREFIX}{name}"),
            known: known.join(", "),
        }
    }
}

/// Why a built-in could not be generated.
#[derive(Clone, PartialEq, Debug, thiserror::Error)]
pub enum BuiltinError {
    /// No such built-in.
    #[error(transparent)]
    Unknown(#[from] UnknownBuiltin),
    /// The shape parameters are out of range.
    #[error("head shape: {0}")]
    Shape(String),
    /// The mesh carried in the binary did not load (a build fault).
    #[error("built-in mesh: {0}")]
    Mesh(String),
}

/// Generates a built-in mesh.
pub fn generate(name: &str, shape: &HeadShape) -> Result<BuiltinMesh, BuiltinError> {
    match name {
        "head" => head(shape),
        "makehuman-head" => makehuman_head(shape),
        other => Err(UnknownBuiltin::mesh(other).into()),
    }
}
