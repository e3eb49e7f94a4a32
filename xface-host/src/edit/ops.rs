//! The editing operations on a face config, each a function of the config and its loaded
//! meshes, so the editor's buttons and `xface fdp auto-zones|fapu|mirror` run the same code.

use std::collections::{BTreeMap, BTreeSet};

use crate::config::{
    DeformerChoice, FaceCheck, FaceConfig, FapuConfig, FeaturePointConfig, InfluenceConfig,
    MorphCategory, MorphSource, MorphTargetConfig, PartRole, RegionConfig, Zone, ZonePoint,
};
use crate::mesh::{Mesh, Part, distance};
use crate::mpeg4::{
    FapMotion, Fapu, FapuEstimate, FeaturePointId, MissingFeaturePoints, fap_info, fap_twin,
};
use crate::plugin_api::{Falloff, FapId};

/// Why an edit could not be made. The config is left as it was.
#[derive(Clone, PartialEq, Debug, thiserror::Error)]
pub enum EditError {
    /// The part is not in the loaded meshes.
    #[error("no loaded part is named `{0}`")]
    UnknownPart(String),
    /// A vertex index past the part's end.
    #[error("part `{part}` has {count} vertices; vertex {vertex} is not one of them")]
    VertexOutOfRange {
        /// The part.
        part: String,
        /// The index given.
        vertex: u32,
        /// The part's vertex count.
        count: usize,
    },
    /// The feature point is not placed.
    #[error("feature point {0} is not placed on the mesh")]
    NotPlaced(FeaturePointId),
    /// The feature point is on the midline.
    #[error("feature point {0} is on the face's midline: it has no left/right twin")]
    NoTwin(FeaturePointId),
    /// No region of that name.
    #[error("the config has no region `{0}`")]
    UnknownRegion(String),
    /// The region does not hold the feature point.
    #[error("region `{region}` has no zone for feature point {point}")]
    NotInRegion {
        /// The region.
        region: String,
        /// The point.
        point: FeaturePointId,
    },
    /// Deformer params that are not RON.
    #[error("the params are not valid RON: {0}")]
    BadParams(String),
    /// FAPU that the feature points do not give.
    #[error(transparent)]
    Fapu(#[from] MissingFeaturePoints),
    /// A morph target whose meshes do not match the face's.
    #[error("{0}")]
    MorphTarget(String),
    /// A zone rule with a distance that selects nothing sensible.
    #[error("a zone's distance must be a positive number, found {0}")]
    BadDistance(f32),
}

/// Where a feature point sits: its part and vertex, and the rest position.
#[derive(Clone, PartialEq, Debug)]
pub struct Placed {
    /// The part.
    pub part: String,
    /// The vertex of the part.
    pub vertex: u32,
    /// Rest position.
    pub position: [f32; 3],
}

/// The placements of a feature point, in config order (a point may sit on several parts).
pub fn placements(config: &FaceConfig, meshes: &FaceCheck, point: FeaturePointId) -> Vec<Placed> {
    let name = point.to_string();
    config
        .feature_points
        .iter()
        .filter(|fp| fp.point == name)
        .filter_map(|fp| {
            let (_, mesh, part) = meshes.part_mesh(&fp.part)?;
            Some(Placed {
                part: fp.part.clone(),
                vertex: fp.vertex,
                position: part.position(mesh, fp.vertex)?,
            })
        })
        .collect()
}

/// The first placement's rest position.
pub fn point_position(
    config: &FaceConfig,
    meshes: &FaceCheck,
    point: FeaturePointId,
) -> Option<[f32; 3]> {
    placements(config, meshes, point)
        .first()
        .map(|p| p.position)
}

fn loaded_part<'m>(meshes: &'m FaceCheck, name: &str) -> Result<(&'m Mesh, &'m Part), EditError> {
    meshes
        .part_mesh(name)
        .map(|(_, mesh, part)| (mesh, part))
        .ok_or_else(|| EditError::UnknownPart(name.to_owned()))
}

/// Places `point` on `vertex` of `part`, replacing its placement on that part. A new point
/// goes before the first listed point that comes after it in the standard's order, so a list
/// kept in order stays in order.
pub fn assign_point(
    config: &mut FaceConfig,
    meshes: &FaceCheck,
    point: FeaturePointId,
    part: &str,
    vertex: u32,
) -> Result<(), EditError> {
    let (_, found) = loaded_part(meshes, part)?;
    if vertex as usize >= found.vertices.len() {
        return Err(EditError::VertexOutOfRange {
            part: part.to_owned(),
            vertex,
            count: found.vertices.len(),
        });
    }
    let name = point.to_string();
    let points = &mut config.feature_points;
    if let Some(existing) = points
        .iter_mut()
        .find(|fp| fp.point == name && fp.part == part)
    {
        existing.vertex = vertex;
        return Ok(());
    }
    let at = points
        .iter()
        .position(|fp| {
            fp.point
                .parse::<FeaturePointId>()
                .is_ok_and(|id| id > point)
        })
        .unwrap_or(points.len());
    points.insert(
        at,
        FeaturePointConfig {
            point: name,
            part: part.to_owned(),
            vertex,
        },
    );
    Ok(())
}

/// Removes `point`'s placement on `part`; true if it had one.
pub fn unassign_point(config: &mut FaceConfig, point: FeaturePointId, part: &str) -> bool {
    let name = point.to_string();
    let before = config.feature_points.len();
    config
        .feature_points
        .retain(|fp| !(fp.point == name && fp.part == part));
    before != config.feature_points.len()
}

/// The vertex of `part` nearest the mirror image of `vertex` across the face's symmetry plane
/// `x = 0` (the MPEG-4 face frame: +x is the face's left); ties go to the lowest index.
pub(crate) fn mirror_vertex(mesh: &Mesh, part: &Part, vertex: u32) -> Option<u32> {
    let p = part.position(mesh, vertex)?;
    Some(vertex_nearest(mesh, part, [-p[0], p[1], p[2]]))
}

/// Where the mirror image of `vertex` of `part` is: the nearest vertex of the same part or of
/// its twin part (the other eyeball), with the part's name.
pub(crate) fn mirror_target(
    config: &FaceConfig,
    meshes: &FaceCheck,
    part: &str,
    vertex: u32,
) -> Option<(String, u32)> {
    let (mesh, found) = loaded_part(meshes, part).ok()?;
    let p = found.position(mesh, vertex)?;
    let image = [-p[0], p[1], p[2]];
    let role = part_role(config, part);
    let twin_role = match role {
        PartRole::LeftEye => PartRole::RightEye,
        PartRole::RightEye => PartRole::LeftEye,
        other => other,
    };
    let mut candidates = vec![part.to_owned()];
    if twin_role != role {
        candidates.extend(
            meshes
                .parts
                .iter()
                .filter(|s| part_role(config, &s.name) == twin_role)
                .map(|s| s.name.clone()),
        );
    }
    let mut best: Option<(String, u32, f32)> = None;
    for name in candidates {
        let Ok((mesh, candidate)) = loaded_part(meshes, &name) else {
            continue;
        };
        let v = vertex_nearest(mesh, candidate, image);
        let d = distance(candidate.position(mesh, v)?, image);
        if best.as_ref().is_none_or(|b| d < b.2) {
            best = Some((name, v, d));
        }
    }
    best.map(|(name, v, _)| (name, v))
}

/// The role the config gives a part (`Other` when it names none).
pub(crate) fn part_role(config: &FaceConfig, part: &str) -> PartRole {
    config
        .meshes
        .iter()
        .flat_map(|m| &m.parts)
        .find(|p| p.name == part)
        .map_or(PartRole::Other, |p| p.role)
}

/// Gives a part of the loaded meshes a role (the skin, an eyeball, the lower teeth…).
pub fn set_part_role(
    config: &mut FaceConfig,
    meshes: &FaceCheck,
    part: &str,
    role: PartRole,
) -> Result<(), EditError> {
    let summary = meshes
        .parts
        .iter()
        .find(|p| p.name == part)
        .ok_or_else(|| EditError::UnknownPart(part.to_owned()))?;
    let mesh = config
        .meshes
        .get_mut(summary.mesh)
        .ok_or_else(|| EditError::UnknownPart(part.to_owned()))?;
    match mesh.parts.iter_mut().find(|p| p.name == part) {
        Some(existing) => existing.role = role,
        None => mesh.parts.push(crate::config::PartConfig {
            name: part.to_owned(),
            role,
            one_sided: false,
        }),
    }
    Ok(())
}

/// The vertex of `part` nearest `point` (ties to the lowest index).
fn vertex_nearest(mesh: &Mesh, part: &Part, point: [f32; 3]) -> u32 {
    let mut best = (0, f32::INFINITY);
    for v in 0..part.vertices.len() as u32 {
        if let Some(p) = part.position(mesh, v) {
            let d = distance(p, point);
            if d < best.1 {
                best = (v, d);
            }
        }
    }
    best.0
}

/// Places `point`'s left/right twin at the mirror image of each of `point`'s placements
/// (`mirror_target`); returns the twin and how many placements it got.
pub fn mirror_point(
    config: &mut FaceConfig,
    meshes: &FaceCheck,
    point: FeaturePointId,
) -> Result<(FeaturePointId, usize), EditError> {
    let twin = point.twin().ok_or(EditError::NoTwin(point))?;
    let placed = placements(config, meshes, point);
    if placed.is_empty() {
        return Err(EditError::NotPlaced(point));
    }
    for p in &placed {
        let (part, vertex) =
            mirror_target(config, meshes, &p.part, p.vertex).ok_or(EditError::NotPlaced(point))?;
        assign_point(config, meshes, twin, &part, vertex)?;
    }
    Ok((twin, placed.len()))
}

/// What [`mirror_all`] did.
#[derive(Clone, Copy, PartialEq, Eq, Debug, Default)]
pub struct MirrorReport {
    /// Feature points placed as the twin of a placed one.
    pub points: usize,
    /// Zones added for a twin beside its counterpart's, in the same region.
    pub zones: usize,
}

/// Completes a half-defined face from its other half: every placed point whose twin is not
/// placed gets its twin placed ([`mirror_point`]), and every zone whose twin point has no
/// zone in any region gets a mirrored one in the same region (the same rule, or the mirrored vertices, with each
/// influence moved to the twin FAP: `raise_l_i_eyebrow` → `raise_r_i_eyebrow`).
pub fn mirror_all(config: &mut FaceConfig, meshes: &FaceCheck) -> Result<MirrorReport, EditError> {
    let mut report = MirrorReport::default();
    let placed: BTreeSet<FeaturePointId> = placed_points(config);
    for &point in &placed {
        if let Some(twin) = point.twin()
            && !placed.contains(&twin)
        {
            mirror_point(config, meshes, point)?;
            report.points += 1;
        }
    }
    let have: BTreeSet<String> = config
        .regions
        .iter()
        .flat_map(|r| &r.points)
        .map(|p| p.point.clone())
        .collect();
    for r in 0..config.regions.len() {
        let region = &config.regions[r];
        let (mesh, part) = loaded_part(meshes, &region.part)?;
        let mut added = Vec::new();
        for zone_point in &region.points {
            let Some(twin) = zone_point
                .point
                .parse::<FeaturePointId>()
                .ok()
                .and_then(FeaturePointId::twin)
            else {
                continue;
            };
            if have.contains(&twin.to_string()) {
                continue;
            }
            let zone = match &zone_point.zone {
                Zone::Indices(indices) => {
                    let mut mirrored: Vec<u32> = indices
                        .iter()
                        .filter_map(|&v| mirror_vertex(mesh, part, v))
                        .collect();
                    mirrored.sort_unstable();
                    mirrored.dedup();
                    Zone::Indices(mirrored)
                }
                other => other.clone(),
            };
            let influences = zone_point
                .influences
                .iter()
                .map(|i| InfluenceConfig {
                    fap: FapId::new(i.fap).map_or(i.fap, |f| u32::from(fap_twin(f).number())),
                    ..i.clone()
                })
                .collect();
            added.push(ZonePoint {
                point: twin.to_string(),
                zone,
                influences,
            });
        }
        report.zones += added.len();
        config.regions[r].points.extend(added);
    }
    Ok(report)
}

/// The feature points the config places, in the standard's order.
pub fn placed_points(config: &FaceConfig) -> BTreeSet<FeaturePointId> {
    config
        .feature_points
        .iter()
        .filter_map(|fp| fp.point.parse().ok())
        .collect()
}

/// The FAPU as far as the placed feature points give them.
pub fn estimate_fapu(config: &FaceConfig, meshes: &FaceCheck) -> FapuEstimate {
    FapuEstimate::from_feature_points(|id| point_position(config, meshes, id))
}

/// Computes the FAPU from the feature points and writes them into the config as explicit
/// values; distances the points do not give are taken from `typed` when given (the values
/// typed in the editor, or the config's own explicit ones), else the error names the points
/// that are missing.
pub fn set_fapu_from_points(
    config: &mut FaceConfig,
    meshes: &FaceCheck,
    typed: Option<Fapu>,
) -> Result<Fapu, EditError> {
    let estimate = estimate_fapu(config, meshes);
    let fapu = match typed {
        Some(typed) => estimate.or(typed),
        None => estimate.complete()?,
    };
    config.fapu = FapuConfig::Explicit(fapu);
    Ok(fapu)
}

/// The FAPU a config gives: its explicit values, or those its feature points give.
pub fn config_fapu(config: &FaceConfig, meshes: &FaceCheck) -> Result<Fapu, EditError> {
    match &config.fapu {
        FapuConfig::Explicit(fapu) => Ok(*fapu),
        FapuConfig::Computed => Ok(estimate_fapu(config, meshes).complete()?),
    }
}

/// The influences a new zone of `point` starts with: every FAP that translates the point, with
/// weight 0.5 (the point then moves by exactly the FAP's amount: 2 · 0.5 · FAP · FAPU).
pub fn default_influences(point: FeaturePointId) -> Vec<InfluenceConfig> {
    point
        .faps()
        .filter(|&fap| matches!(fap_info(fap).motion(), FapMotion::Translation(_)))
        .map(|fap| InfluenceConfig {
            fap: u32::from(fap.number()),
            weight: 0.5,
            falloff: Falloff::Spherical,
        })
        .collect()
}

/// The region a new zone of `point` goes into when the editor or `auto-zones` makes one: one
/// per area of the face, as the standard's groups divide it.
pub fn default_region_name(point: FeaturePointId) -> &'static str {
    match point.group() {
        2 | 8 => "mouth",
        3 => "eyes",
        4 => "brows",
        5 => "cheeks",
        6 => "tongue",
        9 => "nose",
        10 => "ears",
        _ => "head",
    }
}

/// The region a point no region has goes into: its area's ([`default_region_name`]), or, when
/// that region is on another part (the eyeballs beside the lids), `area (part)`.
pub(crate) fn region_for(
    config: &FaceConfig,
    meshes: &FaceCheck,
    point: FeaturePointId,
) -> Result<String, EditError> {
    let part = placements(config, meshes, point)
        .first()
        .ok_or(EditError::NotPlaced(point))?
        .part
        .clone();
    let area = default_region_name(point);
    Ok(match config.regions.iter().find(|r| r.name == area) {
        Some(region) if region.part != part => format!("{area} ({part})"),
        _ => area.to_owned(),
    })
}

/// Where `point`'s zone is: the region's index and the point's index in it.
pub(crate) fn find_zone(
    config: &FaceConfig,
    region: &str,
    point: FeaturePointId,
) -> Option<(usize, usize)> {
    let r = config.regions.iter().position(|r| r.name == region)?;
    let name = point.to_string();
    let p = config.regions[r]
        .points
        .iter()
        .position(|p| p.point == name)?;
    Some((r, p))
}

/// The regions whose zones include `point`, by name.
pub(crate) fn regions_of(config: &FaceConfig, point: FeaturePointId) -> Vec<String> {
    let name = point.to_string();
    config
        .regions
        .iter()
        .filter(|r| r.points.iter().any(|p| p.point == name))
        .map(|r| r.name.clone())
        .collect()
}

/// Gives `point` the zone `zone` in `region` (made, with the raised-cosine deformer on the
/// point's part, if the config has none of that name); a point new to the region starts with
/// [`default_influences`]. Returns true if the zone was new.
pub fn set_zone(
    config: &mut FaceConfig,
    meshes: &FaceCheck,
    region: &str,
    point: FeaturePointId,
    zone: Zone,
) -> Result<bool, EditError> {
    if let Zone::Radius(d) | Zone::Geodesic(d) = zone
        && !(d.is_finite() && d > 0.0)
    {
        return Err(EditError::BadDistance(d));
    }
    if let Some((r, p)) = find_zone(config, region, point) {
        config.regions[r].points[p].zone = zone;
        return Ok(false);
    }
    let r = match config.regions.iter().position(|r| r.name == region) {
        Some(r) => r,
        None => {
            let placed = placements(config, meshes, point);
            let part = placed
                .first()
                .ok_or(EditError::NotPlaced(point))?
                .part
                .clone();
            config.regions.push(RegionConfig {
                name: region.to_owned(),
                part,
                deformer: "raised-cosine".to_owned(),
                params: None,
                points: Vec::new(),
            });
            config.regions.len() - 1
        }
    };
    config.regions[r].points.push(ZonePoint {
        point: point.to_string(),
        zone,
        influences: default_influences(point),
    });
    Ok(true)
}

/// The vertices (part indices, ascending) a zone of `point` in `region` covers now.
pub fn zone_vertices(
    config: &FaceConfig,
    meshes: &FaceCheck,
    region: &str,
    point: FeaturePointId,
) -> Result<Vec<u32>, EditError> {
    let (r, p) = find_zone(config, region, point).ok_or_else(|| EditError::NotInRegion {
        region: region.to_owned(),
        point,
    })?;
    let region = &config.regions[r];
    let centre = placements(config, meshes, point)
        .into_iter()
        .find(|pl| pl.part == region.part)
        .ok_or(EditError::NotPlaced(point))?;
    meshes
        .zone_vertices(&region.part, centre.vertex, &region.points[p].zone)
        .ok_or_else(|| EditError::UnknownPart(region.part.clone()))
}

/// Grows (`steps` > 0) or shrinks (`steps` < 0) a zone: a distance rule by 20% a step; a list
/// of vertices by one ring of neighbours a step (shrinking keeps the feature point's vertex).
pub fn grow_zone(
    config: &mut FaceConfig,
    meshes: &FaceCheck,
    region: &str,
    point: FeaturePointId,
    steps: i32,
) -> Result<(), EditError> {
    let (r, p) = find_zone(config, region, point).ok_or_else(|| EditError::NotInRegion {
        region: region.to_owned(),
        point,
    })?;
    let scale = 1.2f32.powi(steps);
    let zone = match &config.regions[r].points[p].zone {
        Zone::Radius(d) => Zone::Radius(d * scale),
        Zone::Geodesic(d) => Zone::Geodesic(d * scale),
        Zone::Indices(_) | Zone::MovedBy(..) => {
            let part_name = config.regions[r].part.clone();
            let (_, part) = loaded_part(meshes, &part_name)?;
            let centre = placements(config, meshes, point)
                .into_iter()
                .find(|pl| pl.part == part_name)
                .ok_or(EditError::NotPlaced(point))?
                .vertex;
            let mut vertices: BTreeSet<u32> = zone_vertices(config, meshes, region, point)?
                .into_iter()
                .collect();
            let neighbours = neighbour_lists(part);
            for _ in 0..steps.unsigned_abs() {
                vertices = if steps > 0 {
                    ring_grown(&vertices, &neighbours)
                } else {
                    ring_shrunk(&vertices, &neighbours, centre)
                };
            }
            Zone::Indices(vertices.into_iter().collect())
        }
    };
    config.regions[r].points[p].zone = zone;
    Ok(())
}

fn neighbour_lists(part: &Part) -> Vec<Vec<u32>> {
    let mut neighbours = vec![Vec::new(); part.vertices.len()];
    for (a, b) in part.edges() {
        neighbours[a as usize].push(b);
        neighbours[b as usize].push(a);
    }
    neighbours
}

fn ring_grown(zone: &BTreeSet<u32>, neighbours: &[Vec<u32>]) -> BTreeSet<u32> {
    let mut grown = zone.clone();
    for &v in zone {
        grown.extend(neighbours.get(v as usize).into_iter().flatten());
    }
    grown
}

fn ring_shrunk(zone: &BTreeSet<u32>, neighbours: &[Vec<u32>], keep: u32) -> BTreeSet<u32> {
    zone.iter()
        .copied()
        .filter(|&v| {
            v == keep
                || neighbours
                    .get(v as usize)
                    .is_some_and(|n| n.iter().all(|w| zone.contains(w)))
        })
        .collect()
}

/// Paints vertices into (`add`) or out of a zone; the zone becomes a list of vertices.
pub fn paint_zone(
    config: &mut FaceConfig,
    meshes: &FaceCheck,
    region: &str,
    point: FeaturePointId,
    vertices: &[u32],
    add: bool,
) -> Result<(), EditError> {
    let mut zone: BTreeSet<u32> = zone_vertices(config, meshes, region, point)?
        .into_iter()
        .collect();
    if add {
        zone.extend(vertices);
    } else {
        for v in vertices {
            zone.remove(v);
        }
    }
    let (r, p) = find_zone(config, region, point).ok_or_else(|| EditError::NotInRegion {
        region: region.to_owned(),
        point,
    })?;
    config.regions[r].points[p].zone = Zone::Indices(zone.into_iter().collect());
    Ok(())
}

/// What [`auto_zones`] did.
#[derive(Clone, PartialEq, Eq, Debug, Default)]
pub struct AutoZonesReport {
    /// Zones whose rule was replaced.
    pub updated: usize,
    /// Zones added for points no region had (with [`default_influences`]).
    pub added: usize,
    /// Regions made for them ([`default_region_name`]).
    pub regions: Vec<String>,
    /// Placed points left alone because no FAP translates them (the pupils, 7.1, 11.x).
    pub skipped: Vec<FeaturePointId>,
}

/// Gives the chosen points (every placed point when `points` is empty) the zone `rule` — a
/// radius or geodesic distance — in every region that has them; a point no region has gets a
/// zone with its default influences in its area's region. With `resolve`, each zone is
/// written as the vertex list the rule selects (what painting then edits).
pub fn auto_zones(
    config: &mut FaceConfig,
    meshes: &FaceCheck,
    rule: &Zone,
    points: &[FeaturePointId],
    resolve: bool,
) -> Result<AutoZonesReport, EditError> {
    let chosen: Vec<FeaturePointId> = if points.is_empty() {
        placed_points(config).into_iter().collect()
    } else {
        points.to_vec()
    };
    let mut report = AutoZonesReport::default();
    for point in chosen {
        if placements(config, meshes, point).is_empty() {
            return Err(EditError::NotPlaced(point));
        }
        let mut regions = regions_of(config, point);
        if regions.is_empty() {
            if default_influences(point).is_empty() {
                report.skipped.push(point);
                continue;
            }
            let name = region_for(config, meshes, point)?;
            if !config.regions.iter().any(|r| r.name == name) {
                report.regions.push(name.clone());
            }
            regions.push(name);
        }
        for region in regions {
            if set_zone(config, meshes, &region, point, rule.clone())? {
                report.added += 1;
            } else {
                report.updated += 1;
            }
            if resolve {
                let vertices = zone_vertices(config, meshes, &region, point)?;
                set_zone(config, meshes, &region, point, Zone::Indices(vertices))?;
            }
        }
    }
    Ok(report)
}

/// The fields of a deformer's params (RON, `(support: 40.0, anchors: Boundary)`), each as
/// RON text, by name: what the editor's per-parameter fields start from. Params that are not
/// a struct of fields give nothing.
pub fn param_fields(params: &str) -> BTreeMap<String, String> {
    use crate::config::located_ron::{NodeKind, parse};
    // The source text of each field, as written: a value round-tripped through a generic RON
    // value would lose its enum variant names.
    match parse(params).map(|node| node.kind) {
        Ok(NodeKind::Struct(_, fields)) => fields
            .into_iter()
            .filter_map(|f| Some((f.name, params.get(f.value.span)?.to_owned())))
            .collect(),
        _ => BTreeMap::new(),
    }
}

/// Params RON from per-parameter texts (empty ones left out, so they take their defaults),
/// in the order given; empty when every one is.
pub fn params_from_fields<'a>(fields: impl IntoIterator<Item = (&'a str, &'a str)>) -> String {
    let set: Vec<String> = fields
        .into_iter()
        .filter(|(_, value)| !value.trim().is_empty())
        .map(|(name, value)| format!("{name}: {}", value.trim()))
        .collect();
    if set.is_empty() {
        String::new()
    } else {
        format!("({})", set.join(", "))
    }
}

/// Sets a region's deformer and params (RON text; empty for the deformer's defaults).
pub fn set_deformer(
    config: &mut FaceConfig,
    region: &str,
    deformer: &str,
    params: &str,
) -> Result<(), EditError> {
    let choice =
        DeformerChoice::new(deformer, Some(params)).map_err(|e| EditError::BadParams(e.0))?;
    let found = config
        .regions
        .iter_mut()
        .find(|r| r.name == region)
        .ok_or_else(|| EditError::UnknownRegion(region.to_owned()))?;
    found.deformer = choice.name;
    found.params = choice.params;
    Ok(())
}

/// Adds (or replaces) a morph target of this name made of the FAP values given (zeros left
/// out): how a pose set with the editor's sliders becomes a viseme or an expression.
pub fn capture_pose(
    config: &mut FaceConfig,
    name: &str,
    category: MorphCategory,
    faps: &BTreeMap<u32, f32>,
) {
    let values: BTreeMap<u32, f32> = faps
        .iter()
        .filter(|(_, v)| **v != 0.0)
        .map(|(&f, &v)| (f, v))
        .collect();
    upsert_target(config, name, category, MorphSource::Faps(values));
}

/// Adds (or replaces) a morph target given as mesh files (one per config mesh, paths relative
/// to the config's folder, already loaded as `loaded`), after checking each has its rest
/// mesh's vertex count.
pub fn attach_target(
    config: &mut FaceConfig,
    meshes: &FaceCheck,
    name: &str,
    category: MorphCategory,
    files: &[String],
    loaded: &[Mesh],
) -> Result<(), EditError> {
    if files.len() != config.meshes.len() || loaded.len() != files.len() {
        return Err(EditError::MorphTarget(format!(
            "morph target `{name}`: the face has {} mesh(es), {} file(s) were given",
            config.meshes.len(),
            files.len()
        )));
    }
    for (i, (file, target)) in files.iter().zip(loaded).enumerate() {
        let rest =
            meshes.meshes.get(i).and_then(|m| m.mesh()).ok_or_else(|| {
                EditError::MorphTarget(format!("mesh {i} of the face is not loaded"))
            })?;
        if rest.positions.len() != target.positions.len() {
            return Err(EditError::MorphTarget(format!(
                "{file}: {} vertices, the face's mesh has {}: a morph target must have the same \
                 vertices in the same order",
                target.positions.len(),
                rest.positions.len()
            )));
        }
    }
    upsert_target(config, name, category, MorphSource::Meshes(files.to_vec()));
    Ok(())
}

fn upsert_target(
    config: &mut FaceConfig,
    name: &str,
    category: MorphCategory,
    source: MorphSource,
) {
    let target = MorphTargetConfig {
        name: name.to_owned(),
        category,
        source,
    };
    match config.morph_targets.iter_mut().find(|t| t.name == name) {
        Some(existing) => *existing = target,
        None => config.morph_targets.push(target),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn params_split_into_fields_and_back() {
        let fields = param_fields("(support: 40.0, anchors: Vertices([1, 2]))");
        assert_eq!(fields["support"], "40.0");
        assert_eq!(fields["anchors"], "Vertices([1, 2])");
        assert!(param_fields("").is_empty());
        assert!(param_fields("Boundary").is_empty());
        assert_eq!(
            params_from_fields([("support", "40.0"), ("anchors", " ")]),
            "(support: 40.0)"
        );
        assert_eq!(params_from_fields([("support", "")]), "");
    }
}
