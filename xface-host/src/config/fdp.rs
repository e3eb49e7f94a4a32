//! Converting Xface `.fdp` files to face configs and back.
//!
//! Import maps:
//! - the `Rest` entity's meshes to [`super::MeshConfig`]s, its binds to part roles (a submesh
//!   that `<fdp>` items deform and no bind names is the `Skin`; `None` binds are `Other`),
//!   eye pivots to eye centres (Xface stores the negated centre, and its default pivots apply
//!   when a bind gives none);
//! - `<fdp>` items to feature points and to one raised-cosine region per deformed submesh,
//!   keeping the items' order (Xface's per-vertex influence slots depend on it), with the
//!   0-based `fap` attribute turned into a 1-based FAP number;
//! - every entity, `Rest` included, to a morph target, as Xface's morph dictionary has them.
//!
//! Export is the reverse. What an `.fdp` cannot hold (FAP-defined morph targets, other
//! deformers and their params, jaw and head pivots, phoneme maps) is left out with a warning.

use std::path::Path;

use super::{
    ConfigFile, FaceCheck, FaceConfig, Falloff, FapConventions, FapuConfig, FeaturePointConfig,
    InfluenceConfig, MeshConfig, MeshSource, MorphCategory, MorphSource, MorphTargetConfig,
    PartConfig, PartRole, PathRebase, Pivots, RegionConfig, SCHEMA_VERSION, ViewConfig, Zone,
    ZonePoint, check_face,
};
use crate::formats::fdp::{
    BindItem, FdpBind, FdpCategory, FdpEntity, FdpFapu, FdpFile, FdpInfluence, FdpItem, FdpMesh,
    FdpRotation, InfluenceKind,
};
use crate::mesh::{UNNAMED_PART, XFACE_UNNAMED_PART};
use crate::mpeg4::{Fapu, FeaturePointId};
use xface_plugin_api::parse_params;
use xface_raised_cosine::{RaisedCosineParams, XFACE_SLOTS};

/// Xface's eye pivots when a bind gives none (`FDP.h`).
const DEFAULT_LEFT_PIVOT: [f32; 3] = [-33.8, -33.2, -28.8];
const DEFAULT_RIGHT_PIVOT: [f32; 3] = [33.8, -33.2, -28.8];

/// The deformer that reproduces Xface.
pub(crate) const XFACE_DEFORMER: &str = "raised-cosine";

/// Why an `.fdp` could not become a config, or a config an `.fdp`.
#[derive(Clone, PartialEq, Eq, Debug, thiserror::Error)]
pub enum ConversionError {
    /// The `.fdp` has no `Rest` entity, so no face mesh.
    #[error("the .fdp has no `Rest` entity, so it names no face mesh")]
    NoRest,
    /// `<fapu>` lacks some of the five distances.
    #[error("<fapu> gives no {}; a face needs all five FAPU", .0.join(", "))]
    MissingFapu(Vec<&'static str>),
    /// An item names something that is not an MPEG-4 feature point.
    #[error("<fdp name=\"{0}\">: not an MPEG-4 feature point (groups 2 to 11, e.g. 2.1)")]
    UnknownFeaturePoint(String),
    /// The config has problems that stop the export (listed).
    #[error("the config cannot be exported:\n{}", .0.join("\n"))]
    Invalid(Vec<String>),
}

/// The part name a config uses for a submesh an `.fdp` names: Xface's `base_mesh` (the one mesh
/// of an OBJ without `o`/`g` lines) is our unnamed part.
fn part_of_submesh(submesh: &str) -> String {
    if submesh == XFACE_UNNAMED_PART {
        UNNAMED_PART.to_owned()
    } else {
        submesh.to_owned()
    }
}

/// The submesh name an `.fdp` uses for a config's part: the reverse of [`part_of_submesh`].
fn submesh_of_part(part: &str) -> String {
    if part == UNNAMED_PART {
        XFACE_UNNAMED_PART.to_owned()
    } else {
        part.to_owned()
    }
}

/// Builds a face config from an `.fdp`. `name` names the face; `paths` takes mesh paths from
/// the `.fdp`'s folder to the config's; `conventions` says how the face plays FAPs:
/// [`FapConventions::Xface`] reproduces the original engine (its units and directions, its
/// eight influence slots per vertex, its inner/outer lip FAP copies), [`FapConventions::Mpeg4`]
/// follows the standard.
pub fn import_fdp(
    fdp: &FdpFile,
    name: &str,
    paths: &PathRebase,
    conventions: FapConventions,
) -> Result<FaceConfig, ConversionError> {
    let items: Vec<FdpItem> = fdp
        .items
        .iter()
        .map(|item| FdpItem {
            affects: part_of_submesh(&item.affects),
            ..item.clone()
        })
        .collect();
    let rest = fdp
        .entities
        .iter()
        .find(|e| e.alias == "Rest")
        .ok_or(ConversionError::NoRest)?;
    let mesh_path = |mesh: &FdpMesh| {
        paths.rebase(&format!(
            "{}{}",
            mesh.path.as_deref().unwrap_or(""),
            mesh.file
        ))
    };
    for item in &items {
        item.name
            .parse::<FeaturePointId>()
            .map_err(|_| ConversionError::UnknownFeaturePoint(item.name.clone()))?;
    }

    let parts = import_parts(&items, rest);
    let mut meshes: Vec<MeshConfig> = rest
        .meshes
        .iter()
        .map(|m| MeshConfig {
            source: MeshSource::File(mesh_path(m)),
            shape: None,
            parts: Vec::new(),
        })
        .collect();
    for (part, role) in parts {
        // A VRML submesh is named `<file>_<k>`; it belongs to that file.
        let owner = rest
            .meshes
            .iter()
            .position(|m| part.starts_with(&format!("{}_", m.file)))
            .unwrap_or(0);
        if let Some(mesh) = meshes.get_mut(owner) {
            mesh.parts.push(PartConfig {
                name: part,
                role,
                one_sided: false,
            });
        }
    }

    // Grouped by part, in the order the parts first appear, like the regions (and so like an
    // exported `.fdp`, which makes import after export the identity).
    let mut feature_points: Vec<FeaturePointConfig> = Vec::new();
    for item in items_by_part(&items) {
        let placed = feature_points
            .iter()
            .any(|f| f.point == item.name && f.part == item.affects);
        if !placed {
            feature_points.push(FeaturePointConfig {
                point: item.name.clone(),
                part: item.affects.clone(),
                vertex: item.index,
            });
        }
    }

    let roles: Vec<(String, PartRole)> = meshes
        .iter()
        .flat_map(|m| m.parts.iter().map(|p| (p.name.clone(), p.role)))
        .collect();
    let regions = import_regions(&items, &roles, conventions);

    // Only a submesh's first bind counts, for its pivot as for its role.
    let first_of_its_submesh =
        |b: &FdpBind| rest.binds.iter().find(|o| o.submesh == b.submesh) == Some(b);
    let eye = |item: BindItem, default: [f32; 3]| {
        let mut binds = rest.binds.iter();
        binds
            .find(|b| b.item == item && first_of_its_submesh(b))
            .map(|b| {
                let pivot = b.pivot.unwrap_or(default);
                [-pivot[0], -pivot[1], -pivot[2]]
            })
    };
    let pivots = Pivots {
        left_eye: eye(BindItem::LeftEye, DEFAULT_LEFT_PIVOT),
        right_eye: eye(BindItem::RightEye, DEFAULT_RIGHT_PIVOT),
        jaw: None,
        head: None,
    };

    let morph_targets = fdp
        .entities
        .iter()
        .map(|e| MorphTargetConfig {
            name: e.alias.clone(),
            category: match e.category {
                FdpCategory::Expression => MorphCategory::Expression,
                FdpCategory::Modifier => MorphCategory::Modifier,
                FdpCategory::Viseme => MorphCategory::Viseme,
            },
            source: MorphSource::Meshes(e.meshes.iter().map(mesh_path).collect()),
        })
        .collect();

    let view = (fdp.translation.is_some() || fdp.rotation.is_some()).then(|| {
        let rotation = fdp.rotation.unwrap_or(FdpRotation {
            axis: [0.0, 0.0, 1.0],
            angle: 0.0,
        });
        ViewConfig {
            translation: fdp.translation.unwrap_or_default(),
            rotation_axis: rotation.axis,
            rotation_angle: rotation.angle,
        }
    });

    Ok(FaceConfig {
        schema: SCHEMA_VERSION,
        name: name.to_owned(),
        meshes,
        fapu: FapuConfig::Explicit(import_fapu(&fdp.fapu)?),
        fap_conventions: conventions,
        millimetres_per_unit: None,
        every_region: None,
        presets: Default::default(),
        feature_points,
        regions,
        pivots,
        stable_points: Vec::new(),
        morph_targets,
        phoneme_maps: Vec::new(),
        view,
        camera: None,
    })
}

/// The items grouped by the submesh they affect, parts in order of first appearance, items in
/// file order within a part.
fn items_by_part(items: &[FdpItem]) -> Vec<&FdpItem> {
    let mut parts: Vec<&str> = Vec::new();
    for item in items {
        if !parts.contains(&item.affects.as_str()) {
            parts.push(&item.affects);
        }
    }
    parts
        .iter()
        .flat_map(|part| items.iter().filter(move |i| i.affects == *part))
        .collect()
}

fn import_fapu(fapu: &FdpFapu) -> Result<Fapu, ConversionError> {
    let values = [
        ("ES0", fapu.es0),
        ("IRISD0", fapu.irisd0),
        ("ENS0", fapu.ens0),
        ("MNS0", fapu.mns0),
        ("MW0", fapu.mw0),
    ];
    let missing: Vec<&'static str> = values
        .iter()
        .filter(|(_, v)| v.is_none())
        .map(|(n, _)| *n)
        .collect();
    if !missing.is_empty() {
        return Err(ConversionError::MissingFapu(missing));
    }
    let get = |v: Option<f32>| v.unwrap_or_default();
    Ok(Fapu {
        es0: get(fapu.es0),
        irisd0: get(fapu.irisd0),
        ens0: get(fapu.ens0),
        mns0: get(fapu.mns0),
        mw0: get(fapu.mw0),
    })
}

/// Every submesh the `.fdp` names, with its role, in natural name order.
fn import_parts(items: &[FdpItem], rest: &FdpEntity) -> Vec<(String, PartRole)> {
    let mut parts: Vec<(String, PartRole)> = Vec::new();
    for bind in &rest.binds {
        // Xface keeps the first bind of a submesh (std::map::insert).
        let part = part_of_submesh(&bind.submesh);
        if !parts.iter().any(|(name, _)| *name == part) {
            parts.push((part, role_of(bind.item)));
        }
    }
    for item in items {
        if !parts.iter().any(|(name, _)| *name == item.affects) {
            parts.push((item.affects.clone(), PartRole::Skin));
        }
    }
    parts.sort_by_key(|(name, _)| natural_key(name));
    parts
}

/// `alice.wrl_10` sorts after `alice.wrl_9`.
fn natural_key(name: &str) -> (String, u64) {
    let digits = name.len() - name.trim_end_matches(|c: char| c.is_ascii_digit()).len();
    let (stem, number) = name.split_at(name.len() - digits);
    (stem.to_owned(), number.parse().unwrap_or(0))
}

fn role_of(item: BindItem) -> PartRole {
    match item {
        BindItem::Hair => PartRole::Hair,
        BindItem::LeftEye => PartRole::LeftEye,
        BindItem::RightEye => PartRole::RightEye,
        BindItem::LowerTeeth => PartRole::LowerTeeth,
        BindItem::UpperTeeth => PartRole::UpperTeeth,
        BindItem::Tongue => PartRole::Tongue,
        BindItem::None => PartRole::Other,
    }
}

fn bind_item_of(role: PartRole) -> Option<BindItem> {
    match role {
        PartRole::Hair => Some(BindItem::Hair),
        PartRole::LeftEye => Some(BindItem::LeftEye),
        PartRole::RightEye => Some(BindItem::RightEye),
        PartRole::LowerTeeth => Some(BindItem::LowerTeeth),
        PartRole::UpperTeeth => Some(BindItem::UpperTeeth),
        PartRole::Tongue => Some(BindItem::Tongue),
        // `None` binds are how an `.fdp` lists a submesh that nothing moves.
        PartRole::Other => Some(BindItem::None),
        // The skin is what `<fdp>` items deform; an `.fdp` has no bind for it.
        PartRole::Skin => None,
    }
}

/// A region name from a role: `Skin` → `skin`, `LowerTeeth` → `lower_teeth`.
fn region_name(role: PartRole) -> String {
    let mut name = String::new();
    for (i, c) in role.name().chars().enumerate() {
        if c.is_uppercase() && i > 0 {
            name.push('_');
        }
        name.push(c.to_ascii_lowercase());
    }
    name
}

/// One raised-cosine region per deformed submesh, in order of first appearance; under Xface's
/// conventions with Xface's eight influence slots per vertex.
fn import_regions(
    items: &[FdpItem],
    roles: &[(String, PartRole)],
    conventions: FapConventions,
) -> Vec<RegionConfig> {
    let params = match conventions {
        FapConventions::Xface => ron::value::RawValue::from_rust(&RaisedCosineParams::XFACE).ok(),
        FapConventions::Mpeg4 => None,
    };
    let mut regions: Vec<RegionConfig> = Vec::new();
    for item in items {
        let index = match regions.iter().position(|r| r.part == item.affects) {
            Some(i) => i,
            None => {
                let role = roles
                    .iter()
                    .find(|(name, _)| *name == item.affects)
                    .map_or(PartRole::Other, |(_, r)| *r);
                let shared_role = roles.iter().filter(|(_, r)| *r == role).count() > 1;
                let name = if role == PartRole::Other || shared_role {
                    item.affects.clone()
                } else {
                    region_name(role)
                };
                regions.push(RegionConfig {
                    name,
                    part: item.affects.clone(),
                    deformer: XFACE_DEFORMER.to_owned(),
                    params: params.clone(),
                    points: Vec::new(),
                });
                regions.len() - 1
            }
        };
        let influences = item
            .influences
            .iter()
            .map(|i| InfluenceConfig {
                fap: i.fap_index + 1,
                weight: i.weight,
                falloff: match i.kind {
                    InfluenceKind::Spherical => Falloff::Spherical,
                    InfluenceKind::WaveX => Falloff::AlongX,
                    InfluenceKind::WaveY => Falloff::AlongY,
                    InfluenceKind::WaveZ => Falloff::AlongZ,
                },
            })
            .collect();
        regions[index].points.push(ZonePoint {
            point: item.name.clone(),
            zone: Zone::Indices(item.indices.clone()),
            influences,
        });
    }
    regions
}

/// Whether a raised-cosine region keeps Xface's slots, as an `.fdp` implies.
fn has_xface_slots(region: &RegionConfig) -> bool {
    let params: Option<RaisedCosineParams> = region
        .params
        .as_ref()
        .and_then(|p| parse_params(Some(p.get_ron())).ok());
    region.deformer != XFACE_DEFORMER || params == Some(RaisedCosineParams::XFACE)
}

/// An `.fdp` made from a config, and what it had to leave out.
#[derive(Clone, PartialEq, Debug)]
pub struct Exported {
    /// The file.
    pub fdp: FdpFile,
    /// What the `.fdp` format could not hold.
    pub warnings: Vec<String>,
}

/// Builds an `.fdp` from a config; `paths` takes mesh paths from the config's folder to the
/// `.fdp`'s. Meshes are loaded only when needed: for computed FAPU and for zones given as a
/// radius or geodesic distance.
pub fn export_fdp(file: &ConfigFile, paths: &PathRebase) -> Result<Exported, ConversionError> {
    let config = &file.config;
    let needs_meshes = matches!(config.fapu, FapuConfig::Computed)
        || config
            .regions
            .iter()
            .flat_map(|r| &r.points)
            .any(|p| !matches!(p.zone, Zone::Indices(_)));
    let check = needs_meshes.then(|| check_face(file));
    if let Some(check) = check.as_ref().filter(|c| !c.problems.is_empty()) {
        return Err(ConversionError::Invalid(
            check.problems.iter().map(ToString::to_string).collect(),
        ));
    }
    let mut warnings = Vec::new();

    let fapu = match (&config.fapu, check.as_ref().and_then(|c| c.fapu)) {
        (FapuConfig::Explicit(fapu), _) => *fapu,
        (FapuConfig::Computed, Some(fapu)) => fapu,
        (FapuConfig::Computed, None) => {
            return Err(ConversionError::Invalid(vec![
                "the FAPU could not be computed".to_owned(),
            ]));
        }
    };
    let fdp_fapu = FdpFapu {
        es0: Some(fapu.es0),
        irisd0: Some(fapu.irisd0),
        ens0: Some(fapu.ens0),
        mns0: Some(fapu.mns0),
        mw0: Some(fapu.mw0),
    };

    let mut entities: Vec<FdpEntity> = Vec::new();
    for target in &config.morph_targets {
        match &target.source {
            MorphSource::Meshes(files) => entities.push(FdpEntity {
                alias: target.name.clone(),
                category: match target.category {
                    MorphCategory::Expression => FdpCategory::Expression,
                    MorphCategory::Modifier => FdpCategory::Modifier,
                    MorphCategory::Viseme => FdpCategory::Viseme,
                },
                meshes: files
                    .iter()
                    .map(|f| export_mesh(&paths.rebase(f)))
                    .collect(),
                binds: Vec::new(),
            }),
            MorphSource::Faps(_) => warnings.push(format!(
                "morph target `{}` is defined by FAP values, which an .fdp cannot hold; left out",
                target.name
            )),
        }
    }
    if !entities.iter().any(|e| e.alias == "Rest") {
        let meshes = config
            .meshes
            .iter()
            .filter_map(|m| match &m.source {
                MeshSource::File(f) => Some(export_mesh(&paths.rebase(f))),
                MeshSource::Builtin(name) => {
                    warnings.push(format!("the built-in mesh `{name}` has no file an .fdp could name; export it with `xface builtin export {name}` and edit the .fdp's <mesh>"));
                    None
                }
            })
            .collect();
        entities.insert(
            0,
            FdpEntity {
                alias: "Rest".to_owned(),
                category: FdpCategory::Expression,
                meshes,
                binds: Vec::new(),
            },
        );
    }
    let binds = export_binds(config);
    if let Some(rest) = entities.iter_mut().find(|e| e.alias == "Rest") {
        rest.binds = binds;
    }

    let items = export_items(file, check.as_ref(), &mut warnings);
    if config.pivots.jaw.is_some() || config.pivots.head.is_some() {
        warnings.push("jaw and head pivots have no place in an .fdp; left out".to_owned());
    }
    if !config.phoneme_maps.is_empty() {
        warnings.push("phoneme maps have no place in an .fdp; left out".to_owned());
    }

    let fdp = FdpFile {
        version: "0.2".to_owned(),
        fapu: fdp_fapu,
        translation: config.view.as_ref().map(|v| v.translation),
        rotation: config.view.as_ref().map(|v| FdpRotation {
            axis: v.rotation_axis,
            angle: v.rotation_angle,
        }),
        entities,
        items,
    };
    Ok(Exported { fdp, warnings })
}

/// `faces/alice.wrl` → `<mesh file="alice.wrl" format="wrl" path="faces/">`.
fn export_mesh(file: &str) -> FdpMesh {
    let (path, name) = match file.rfind('/') {
        Some(slash) => (Some(file[..=slash].to_owned()), &file[slash + 1..]),
        None => (None, file),
    };
    let format = Path::new(name)
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_owned);
    FdpMesh {
        file: name.to_owned(),
        format,
        path,
    }
}

fn export_binds(config: &FaceConfig) -> Vec<FdpBind> {
    let negated = |p: [f32; 3]| [-p[0], -p[1], -p[2]];
    config
        .meshes
        .iter()
        .flat_map(|m| &m.parts)
        .filter_map(|part| {
            let item = bind_item_of(part.role)?;
            let pivot = match item {
                BindItem::LeftEye => config.pivots.left_eye.map(negated),
                BindItem::RightEye => config.pivots.right_eye.map(negated),
                _ => None,
            };
            Some(FdpBind {
                submesh: submesh_of_part(&part.name),
                item,
                pivot,
            })
        })
        .collect()
}

fn export_items(
    file: &ConfigFile,
    check: Option<&FaceCheck>,
    warnings: &mut Vec<String>,
) -> Vec<FdpItem> {
    let config = &file.config;
    let mut items = Vec::new();
    for region in &config.regions {
        if region.deformer != XFACE_DEFORMER {
            warnings.push(format!(
                "region `{}` uses deformer `{}`; Xface deforms every zone by raised cosine",
                region.name, region.deformer
            ));
        }
        if !has_xface_slots(region) {
            warnings.push(format!(
                "region `{}`: an .fdp has no deformer params; Xface keeps {XFACE_SLOTS} influences per vertex",
                region.name
            ));
        }
        for point in &region.points {
            let vertex = config
                .feature_points
                .iter()
                .find(|f| f.point == point.point && f.part == region.part)
                .map_or(0, |f| f.vertex);
            let indices = match &point.zone {
                Zone::Indices(indices) => {
                    let mut sorted = indices.clone();
                    sorted.sort_unstable();
                    sorted.dedup();
                    sorted
                }
                rule => resolve_zone(check, &region.part, vertex, rule),
            };
            if point
                .influences
                .iter()
                .any(|i| i.falloff == Falloff::Uniform)
            {
                warnings.push(format!(
                    "region `{}`, point {}: Xface has no uniform falloff; written as spherical",
                    region.name, point.point
                ));
            }
            let influences = point
                .influences
                .iter()
                .map(|i| FdpInfluence {
                    weight: i.weight,
                    fap_index: i.fap.saturating_sub(1),
                    kind: match i.falloff {
                        Falloff::Spherical | Falloff::Uniform => InfluenceKind::Spherical,
                        Falloff::AlongX => InfluenceKind::WaveX,
                        Falloff::AlongY => InfluenceKind::WaveY,
                        Falloff::AlongZ => InfluenceKind::WaveZ,
                    },
                })
                .collect();
            items.push(FdpItem {
                name: point.point.clone(),
                index: vertex,
                affects: submesh_of_part(&region.part),
                indices,
                influences,
            });
        }
    }
    items
}

/// The vertices of a zone given by a rule, from the loaded meshes.
fn resolve_zone(check: Option<&FaceCheck>, part_name: &str, center: u32, zone: &Zone) -> Vec<u32> {
    check
        .and_then(|c| c.zone_vertices(part_name, center, zone))
        .unwrap_or_default()
}
