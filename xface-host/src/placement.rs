//! Placing feature points on a mesh by rules, reproducibly.
//!
//! A face that comes with blendshapes says where its features are: the vertex a smile moves
//! most is a mouth corner, the one a blink moves most the middle of an upper eyelid. A
//! placement file (RON) lists, for each MPEG-4 feature point, which vertices may hold it
//! (a side of the face, moved or kept still by given morph targets, above or below points
//! already placed, near one) and how to choose among them (the one a morph moves most, the one
//! furthest in a direction, the one nearest a point, the mirror image of a placed point). Ties
//! go to the lowest vertex index, so the same files always give the same vertices.
//!
//! ```ron
//! Placement(
//!     mesh: "head.obj",
//!     morphs: {"jawOpen": "head_jawOpen.obj", "mouthStretchLeft": "head_stretchL.obj"},
//!     points: [
//!         Place(point: "8.3", side: Left, pick: MostMoved("mouthStretchLeft")),
//!         Place(point: "8.4", pick: Mirror("8.3")),
//!         Place(point: "2.3", side: Middle, moved: [("jawOpen", 0.5)], pick: Extreme((0, 1, 0))),
//!     ],
//! )
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use xface_plugin_api::Vec3;

use crate::config::located_ron;
use crate::config::{FeaturePointConfig, normalize};
use crate::mesh::{Mesh, Part, distance, load_obj};
use crate::mpeg4::{Fapu, FeaturePointId};

/// A placement file.
#[derive(Clone, Debug, Deserialize)]
#[serde(rename = "Placement")]
pub struct PlacementRules {
    /// The rest mesh, relative to the placement file.
    pub mesh: String,
    /// The part to place points on (`default` for an OBJ without objects or groups).
    #[serde(default = "default_part")]
    pub part: String,
    /// Morph targets by name, relative to the placement file; same vertices as the mesh.
    #[serde(default)]
    pub morphs: BTreeMap<String, String>,
    /// Vertices with `|x|` at most this are on the midline.
    #[serde(default = "default_midline")]
    pub midline: f32,
    /// The points, placed in order (a rule may refer to points placed before it).
    pub points: Vec<Place>,
    /// Points that have no vertex on this mesh but are needed for the FAPU (the pupils of a
    /// head without eyes), as positions.
    #[serde(default)]
    pub virtual_points: Vec<VirtualPoint>,
    /// Where the head turns (feature point 7.1, the top of the spine).
    #[serde(default)]
    pub head_pivot: Option<Target>,
}

fn default_part() -> String {
    "default".to_owned()
}

fn default_midline() -> f32 {
    1e-3
}

/// Which side of the face a point is on.
#[derive(Clone, Copy, PartialEq, Eq, Debug, Default, Deserialize)]
pub enum Side {
    /// Anywhere.
    #[default]
    Any,
    /// The face's own left, `x` above the midline tolerance.
    Left,
    /// The face's own right.
    Right,
    /// On the midline.
    Middle,
}

/// How to choose among the candidates.
#[derive(Clone, Debug, Deserialize)]
pub enum Pick {
    /// The one this morph target moves most.
    MostMoved(String),
    /// The one furthest along this direction.
    Extreme(Vec3),
    /// The one nearest this target.
    Nearest(Target),
    /// The vertex nearest the mirror image (x negated) of a placed point.
    Mirror(String),
}

/// A position defined from the mesh.
#[derive(Clone, Debug, Deserialize)]
pub enum Target {
    /// A placed (or virtual) point.
    Point(String),
    /// The midpoint of two.
    Between(String, String),
    /// The centre of the bounding box of the vertices whose height lies between two points'
    /// heights (a box, not a centroid: the face's dense vertices would pull a centroid forward).
    CentreBetweenHeights(String, String),
}

/// One feature point and its rule.
#[derive(Clone, Debug, Deserialize)]
#[serde(rename = "Place")]
pub struct Place {
    /// `group.index`.
    pub point: String,
    /// The side it is on.
    #[serde(default)]
    pub side: Side,
    /// Candidates must move by at least this fraction of the morph's largest displacement.
    #[serde(default)]
    pub moved: Vec<(String, f32)>,
    /// Candidates must move by at most this fraction of the morph's largest displacement.
    #[serde(default)]
    pub still: Vec<(String, f32)>,
    /// Candidates must be higher than this point.
    #[serde(default)]
    pub above: Option<String>,
    /// Candidates must be lower than this point.
    #[serde(default)]
    pub below: Option<String>,
    /// Candidates must be within this distance of this point.
    #[serde(default)]
    pub near: Option<(String, f32)>,
    /// The choice among the candidates.
    pub pick: Pick,
}

/// A point placed at a position rather than a vertex.
#[derive(Clone, Debug, Deserialize)]
#[serde(rename = "Virtual")]
pub struct VirtualPoint {
    /// `group.index`.
    pub point: String,
    /// Where.
    pub at: Target,
}

/// What a placement produced.
#[derive(Clone, Debug, PartialEq)]
pub struct Placement {
    /// The part the points are on.
    pub part: String,
    /// Each point and its vertex (part index, file order).
    pub points: Vec<(FeaturePointId, u32)>,
    /// The FAPU from the placed and virtual points.
    pub fapu: Fapu,
    /// The head pivot, when asked for.
    pub head_pivot: Option<Vec3>,
}

impl Placement {
    /// The points as config entries.
    pub fn feature_points(&self) -> Vec<FeaturePointConfig> {
        self.points
            .iter()
            .map(|(id, vertex)| FeaturePointConfig {
                point: id.to_string(),
                part: self.part.clone(),
                vertex: *vertex,
            })
            .collect()
    }
}

/// Why a placement failed.
#[derive(Debug, thiserror::Error)]
pub enum PlacementError {
    /// The rules file could not be read or parsed.
    #[error("{0}")]
    Rules(String),
    /// A mesh could not be loaded or does not match.
    #[error("{0}")]
    Mesh(String),
    /// A rule could not be followed.
    #[error("point {point}: {message}")]
    Rule {
        /// The point being placed.
        point: String,
        /// Why.
        message: String,
    },
}

/// Reads a placement file and places its points.
pub fn place_from_file(path: &Path) -> Result<Placement, PlacementError> {
    let text = crate::files::read_input_text(path)
        .map_err(|e| PlacementError::Rules(format!("{}: {e}", path.display())))?;
    let rules = read_rules(&text, path)?;
    let folder = path.parent().unwrap_or(Path::new("."));
    place(&rules, folder)
}

/// Parses placement rules (`path` names them in messages).
pub fn read_rules(text: &str, path: &Path) -> Result<PlacementRules, PlacementError> {
    located_ron::from_text(text, path).map_err(PlacementError::Rules)
}

struct Placer<'m> {
    mesh: &'m Mesh,
    part: &'m Part,
    /// Per morph, per part vertex: how far it moves.
    motion: BTreeMap<String, Vec<f32>>,
    midline: f32,
    placed: BTreeMap<String, Vec3>,
}

/// Places the points of `rules`, with paths relative to `folder`.
pub(crate) fn place(rules: &PlacementRules, folder: &Path) -> Result<Placement, PlacementError> {
    let load = |file: &str| -> Result<Mesh, PlacementError> {
        let path: PathBuf = normalize(&folder.join(file));
        load_obj(&path)
            .map(|o| o.mesh)
            .map_err(|e| PlacementError::Mesh(e.to_string()))
    };
    let mesh = load(&rules.mesh)?;
    let part = mesh
        .part(&rules.part)
        .ok_or_else(|| PlacementError::Mesh(format!("{}: no part `{}`", rules.mesh, rules.part)))?;
    let mut motion = BTreeMap::new();
    for (name, file) in &rules.morphs {
        let target = load(file)?;
        if target.positions.len() != mesh.positions.len() {
            return Err(PlacementError::Mesh(format!(
                "morph `{name}` ({file}) has {} vertices, the mesh {}",
                target.positions.len(),
                mesh.positions.len()
            )));
        }
        let moved: Vec<f32> = part
            .vertices
            .iter()
            .map(|&g| distance(mesh.positions[g as usize], target.positions[g as usize]))
            .collect();
        motion.insert(name.clone(), moved);
    }
    let mut placer = Placer {
        mesh: &mesh,
        part,
        motion,
        midline: rules.midline,
        placed: BTreeMap::new(),
    };
    let mut points = Vec::new();
    for rule in &rules.points {
        let fail = |message: String| PlacementError::Rule {
            point: rule.point.clone(),
            message,
        };
        let id: FeaturePointId = rule
            .point
            .parse()
            .map_err(|e: crate::mpeg4::UnknownFeaturePoint| fail(e.to_string()))?;
        let vertex = placer.place(rule).map_err(fail)?;
        placer
            .placed
            .insert(rule.point.clone(), placer.position(vertex));
        points.push((id, vertex));
    }
    for virtual_point in &rules.virtual_points {
        let at = placer
            .target(&virtual_point.at)
            .map_err(|message| PlacementError::Rule {
                point: virtual_point.point.clone(),
                message,
            })?;
        placer.placed.insert(virtual_point.point.clone(), at);
    }
    let fapu = Fapu::from_feature_points(|id| placer.placed.get(&id.to_string()).copied())
        .map_err(|e| PlacementError::Rule {
            point: "FAPU".into(),
            message: e.to_string(),
        })?;
    let head_pivot = match &rules.head_pivot {
        Some(target) => Some(
            placer
                .target(target)
                .map_err(|message| PlacementError::Rule {
                    point: "head pivot".into(),
                    message,
                })?,
        ),
        None => None,
    };
    Ok(Placement {
        part: rules.part.clone(),
        points,
        fapu,
        head_pivot,
    })
}

impl Placer<'_> {
    fn position(&self, local: u32) -> Vec3 {
        self.part
            .position(self.mesh, local)
            .unwrap_or([f32::NAN; 3])
    }

    fn point(&self, name: &str) -> Result<Vec3, String> {
        self.placed
            .get(name)
            .copied()
            .ok_or_else(|| format!("refers to point {name}, which is not placed before it"))
    }

    fn motion(&self, morph: &str) -> Result<&[f32], String> {
        self.motion
            .get(morph)
            .map(Vec::as_slice)
            .ok_or_else(|| format!("refers to morph `{morph}`, which `morphs` does not list"))
    }

    fn target(&self, target: &Target) -> Result<Vec3, String> {
        match target {
            Target::Point(name) => self.point(name),
            Target::Between(a, b) => {
                let (a, b) = (self.point(a)?, self.point(b)?);
                Ok([0, 1, 2].map(|k| (a[k] + b[k]) / 2.0))
            }
            Target::CentreBetweenHeights(a, b) => {
                let (a, b) = (self.point(a)?[1], self.point(b)?[1]);
                let (low, high) = (a.min(b), a.max(b));
                let mut bounds = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
                for v in 0..self.part.vertices.len() as u32 {
                    let p = self.position(v);
                    if (low..=high).contains(&p[1]) {
                        for (k, &c) in p.iter().enumerate() {
                            bounds.0[k] = bounds.0[k].min(c);
                            bounds.1[k] = bounds.1[k].max(c);
                        }
                    }
                }
                if bounds.0[0] > bounds.1[0] {
                    return Err("no vertex lies between those heights".into());
                }
                Ok([0, 1, 2].map(|k| (bounds.0[k] + bounds.1[k]) / 2.0))
            }
        }
    }

    fn candidates(&self, rule: &Place) -> Result<Vec<u32>, String> {
        let mut thresholds = Vec::new();
        for (morph, fraction) in &rule.moved {
            let m = self.motion(morph)?;
            thresholds.push((m, fraction * m.iter().copied().fold(0.0, f32::max), true));
        }
        for (morph, fraction) in &rule.still {
            let m = self.motion(morph)?;
            thresholds.push((m, fraction * m.iter().copied().fold(0.0, f32::max), false));
        }
        let above = rule.above.as_deref().map(|p| self.point(p)).transpose()?;
        let below = rule.below.as_deref().map(|p| self.point(p)).transpose()?;
        let near = match &rule.near {
            Some((p, radius)) => Some((self.point(p)?, *radius)),
            None => None,
        };
        let candidates: Vec<u32> = (0..self.part.vertices.len() as u32)
            .filter(|&v| {
                let p = self.position(v);
                let side = match rule.side {
                    Side::Any => true,
                    Side::Left => p[0] > self.midline,
                    Side::Right => p[0] < -self.midline,
                    Side::Middle => p[0].abs() <= self.midline,
                };
                side && thresholds.iter().all(|(m, limit, at_least)| {
                    if *at_least {
                        m[v as usize] >= *limit
                    } else {
                        m[v as usize] <= *limit
                    }
                }) && above.is_none_or(|a| p[1] > a[1])
                    && below.is_none_or(|b| p[1] < b[1])
                    && near.is_none_or(|(c, r)| distance(p, c) <= r)
            })
            .collect();
        if candidates.is_empty() {
            return Err("no vertex meets the rule's conditions".into());
        }
        Ok(candidates)
    }

    fn place(&self, rule: &Place) -> Result<u32, String> {
        let candidates = self.candidates(rule)?;
        let best_by = |score: &dyn Fn(u32) -> f32| -> u32 {
            // The first of equals wins: candidates are in index order and only a strictly
            // better score replaces the best.
            let mut best = (candidates[0], score(candidates[0]));
            for &v in &candidates[1..] {
                let s = score(v);
                if s > best.1 {
                    best = (v, s);
                }
            }
            best.0
        };
        Ok(match &rule.pick {
            Pick::MostMoved(morph) => {
                let m = self.motion(morph)?;
                best_by(&|v| m[v as usize])
            }
            Pick::Extreme(direction) => best_by(&|v| {
                let p = self.position(v);
                p[0] * direction[0] + p[1] * direction[1] + p[2] * direction[2]
            }),
            Pick::Nearest(target) => {
                let t = self.target(target)?;
                best_by(&|v| -distance(self.position(v), t))
            }
            Pick::Mirror(point) => {
                let p = self.point(point)?;
                let mirrored = [-p[0], p[1], p[2]];
                best_by(&|v| -distance(self.position(v), mirrored))
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 5 x 5 grid in x, y from -2 to 2; the morph `lift` moves (1, 1) up by 1 and its
    /// neighbours by 0.5.
    fn write_grid(dir: &Path) {
        let mut neutral = String::new();
        let mut lifted = String::new();
        for y in -2..=2 {
            for x in -2..=2 {
                neutral.push_str(&format!("v {x} {y} 0\n"));
                let lift = match (x - 1i32).abs() + (y - 1i32).abs() {
                    0 => 1.0,
                    1 => 0.5,
                    _ => 0.0,
                };
                lifted.push_str(&format!("v {x} {} 0\n", y as f32 + lift));
            }
        }
        let faces: String = (0..4)
            .flat_map(|r| (0..4).map(move |c| (r, c)))
            .map(|(r, c)| {
                let a = r * 5 + c + 1;
                format!("f {a} {} {}\nf {a} {} {}\n", a + 1, a + 6, a + 6, a + 5)
            })
            .collect();
        std::fs::write(dir.join("grid.obj"), format!("{neutral}{faces}")).unwrap();
        std::fs::write(dir.join("lift.obj"), format!("{lifted}{faces}")).unwrap();
    }

    fn run(dir: &Path, points: &str) -> Result<Placement, PlacementError> {
        let text = format!(
            "Placement(mesh: \"grid.obj\", morphs: {{\"lift\": \"lift.obj\"}}, points: [{points}], \
             virtual_points: [Virtual(point: \"3.6\", at: Point(\"3.5\")), Virtual(point: \"3.3\", at: Point(\"3.1\")), \
             Virtual(point: \"3.4\", at: Point(\"3.2\")), Virtual(point: \"8.4\", at: Point(\"8.3\")), Virtual(point: \"2.2\", at: Point(\"9.15\"))])"
        );
        std::fs::write(dir.join("rules.ron"), text).unwrap();
        place_from_file(&dir.join("rules.ron"))
    }

    const EVERYTHING: &str = "Place(point: \"8.3\", side: Left, pick: MostMoved(\"lift\")), \
        Place(point: \"3.5\", pick: Mirror(\"8.3\")), \
        Place(point: \"3.1\", side: Middle, moved: [(\"lift\", 0.4)], pick: Extreme((0, 1, 0))), \
        Place(point: \"3.2\", side: Right, below: Some(\"3.5\"), pick: Nearest(Between(\"8.3\", \"3.5\"))), \
        Place(point: \"9.15\", side: Any, near: Some((\"8.3\", 1.5)), still: [(\"lift\", 0.0)], pick: Extreme((1, -1, 0)))";

    #[test]
    fn rules_pick_the_vertices_they_describe() {
        let dir = tempfile::tempdir().unwrap();
        write_grid(dir.path());
        let placement = run(dir.path(), EVERYTHING).unwrap();
        let at = |v: u32| {
            let (x, y) = (v % 5, v / 5);
            (x as i32 - 2, y as i32 - 2)
        };
        let placed: Vec<(String, (i32, i32))> = placement
            .points
            .iter()
            .map(|(id, v)| (id.to_string(), at(*v)))
            .collect();
        let expected = [
            ("8.3", (1, 1)),  // moved most by `lift`
            ("3.5", (-1, 1)), // its mirror
            ("3.1", (0, 1)),  // the highest midline vertex `lift` moves by 0.4 or more
            ("3.2", (-1, 0)), // right of the midline, lower than 3.5, nearest (0, 1)
            ("9.15", (2, 0)), // within 1.5 of (1, 1), not moved: furthest along (1, -1)
        ];
        let expected: Vec<(String, (i32, i32))> =
            expected.iter().map(|(p, a)| (p.to_string(), *a)).collect();
        assert_eq!(placed, expected);
        // ES0 = 3.5.x - 3.6.x = 0 here (3.6 is 3.5): the FAPU come from the placed points.
        assert_eq!(placement.fapu.es0, 0.0);
        assert_eq!(placement.fapu.mw0, 0.0);
    }

    #[test]
    fn rule_errors_name_the_point() {
        let dir = tempfile::tempdir().unwrap();
        write_grid(dir.path());
        let err = run(
            dir.path(),
            "Place(point: \"8.3\", pick: MostMoved(\"smile\"))",
        )
        .unwrap_err();
        assert_eq!(
            err.to_string(),
            "point 8.3: refers to morph `smile`, which `morphs` does not list"
        );
        let err = run(dir.path(), "Place(point: \"8.3\", pick: Mirror(\"8.4\"))").unwrap_err();
        assert_eq!(
            err.to_string(),
            "point 8.3: refers to point 8.4, which is not placed before it"
        );
        let err = run(dir.path(), "Place(point: \"8.3\", side: Middle, moved: [(\"lift\", 0.9)], pick: Extreme((0, 1, 0)))").unwrap_err();
        assert_eq!(
            err.to_string(),
            "point 8.3: no vertex meets the rule's conditions"
        );
    }
}
