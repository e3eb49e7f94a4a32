//! Target shapes to fit: an OBJ with the topology of one of the face's meshes, or feature-point
//! positions (CSV `point,x,y,z`, or RON `{"2.1": (x, y, z), …}`), in the face's mesh units.

use std::collections::BTreeMap;
use std::path::Path;

use xface_plugin_api::Vec3;

use crate::face::Face;
use crate::mesh::MeshError;
use crate::mpeg4::FeaturePointId;

/// A shape the face should take.
#[derive(Clone, Debug, PartialEq)]
pub enum TargetShape {
    /// Where the face vertices `first..first + positions.len()` are (one mesh, or the face).
    Vertices {
        /// The first face vertex.
        first: u32,
        /// Their positions.
        positions: Vec<Vec3>,
    },
    /// Where some feature points are.
    Points(Vec<(FeaturePointId, Vec3)>),
}

/// Why a target could not be read or does not fit the face.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TargetError {
    /// The OBJ could not be read.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// The file could not be read.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The OBJ has as many vertices as none of the face's meshes.
    #[error(
        "{file}: expected the vertices of one of the face's meshes ({expected}), found {found}"
    )]
    Topology {
        /// The file.
        file: String,
        /// The meshes' vertex counts, in words.
        expected: String,
        /// The OBJ's vertex count.
        found: usize,
    },
    /// The OBJ has a mesh's vertex count but not its vertex order.
    #[error(
        "{file}: its {vertices} vertices are not numbered as mesh {mesh}'s: the median edge changes length by {change:.0} % from rest (a renumbered or another mesh?)"
    )]
    Renumbered {
        /// The file.
        file: String,
        /// The mesh it matched by count.
        mesh: usize,
        /// Its vertex count.
        vertices: usize,
        /// The median relative change of the edges' lengths, in percent.
        change: f64,
    },
    /// A line or value of a points file is malformed.
    #[error("{file}:{line}: expected {expected}, found {found}")]
    Syntax {
        /// The file.
        file: String,
        /// The line, from 1.
        line: usize,
        /// What was expected.
        expected: String,
        /// What was there.
        found: String,
    },
    /// The file's extension names no target format.
    #[error("{file}: expected a target `.obj`, `.csv` or `.ron`, found `{found}`")]
    Format {
        /// The file.
        file: String,
        /// Its extension.
        found: String,
    },
}

/// The largest median change of edge lengths an OBJ of the mesh's topology may have: a shape
/// of the same numbering keeps most edges nearly as they are; another numbering breaks them.
const MOST_MEDIAN_EDGE_CHANGE: f64 = 0.25;

impl TargetShape {
    /// Where face vertex `v` is, if the target gives it.
    pub(crate) fn vertex(&self, v: u32) -> Option<Vec3> {
        match self {
            TargetShape::Vertices { first, positions } => {
                positions.get(v.checked_sub(*first)? as usize).copied()
            }
            TargetShape::Points(_) => None,
        }
    }

    /// Where feature point `id` (on face vertex `v`) is, if the target gives it.
    pub(crate) fn point(&self, id: FeaturePointId, v: u32) -> Option<Vec3> {
        match self {
            TargetShape::Vertices { .. } => self.vertex(v),
            TargetShape::Points(points) => points.iter().find(|(p, _)| *p == id).map(|(_, q)| *q),
        }
    }

    /// Reads a target for `face`, by its extension.
    pub fn read(path: &Path, face: &Face) -> Result<TargetShape, TargetError> {
        let file = path.display().to_string();
        let extension = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        match extension.as_str() {
            "obj" => {
                let mesh = crate::mesh::load_obj(path)?.mesh;
                TargetShape::of_mesh(face, mesh.positions, &file)
            }
            "csv" | "ron" => {
                let text =
                    crate::files::read_input_text(path).map_err(|source| TargetError::Io {
                        file: file.clone(),
                        source,
                    })?;
                if extension == "csv" {
                    points_of_csv(&text, &file)
                } else {
                    points_of_ron(&text, &file)
                }
            }
            _ => Err(TargetError::Format {
                file,
                found: extension,
            }),
        }
    }

    /// The positions of one of `face`'s meshes, the one with as many vertices (the first such),
    /// checked to be numbered as it is.
    pub(crate) fn of_mesh(
        face: &Face,
        positions: Vec<Vec3>,
        file: &str,
    ) -> Result<TargetShape, TargetError> {
        let counts: Vec<usize> = (0..face.meshes.len())
            .map(|m| face.mesh_range(m).len())
            .collect();
        let Some(mesh) = counts.iter().position(|&c| c == positions.len()) else {
            let expected = counts
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ");
            return Err(TargetError::Topology {
                file: file.to_owned(),
                expected,
                found: positions.len(),
            });
        };
        let range = face.mesh_range(mesh);
        let change = median_edge_change(face, range.clone(), &positions);
        if change > MOST_MEDIAN_EDGE_CHANGE {
            return Err(TargetError::Renumbered {
                file: file.to_owned(),
                mesh,
                vertices: positions.len(),
                change: change * 100.0,
            });
        }
        Ok(TargetShape::Vertices {
            first: range.start as u32,
            positions,
        })
    }
}

/// The median, over the triangle edges within `range`, of `|length − rest length| / rest length`.
fn median_edge_change(face: &Face, range: std::ops::Range<usize>, positions: &[Vec3]) -> f64 {
    let rest = face.rest_positions();
    let length = |a: Vec3, b: Vec3| f64::from(crate::mesh::distance(a, b));
    let mut changes: Vec<f64> = face
        .triangles()
        .iter()
        .filter(|t| t.iter().all(|&v| range.contains(&(v as usize))))
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .filter_map(|(a, b)| {
            let at_rest = length(rest[a as usize], rest[b as usize]);
            let (i, j) = (a as usize - range.start, b as usize - range.start);
            (at_rest > 0.0).then(|| (length(positions[i], positions[j]) - at_rest).abs() / at_rest)
        })
        .collect();
    if changes.is_empty() {
        return 0.0;
    }
    let middle = changes.len() / 2;
    *changes.select_nth_unstable_by(middle, f64::total_cmp).1
}

fn syntax(file: &str, line: usize, expected: &str, found: &str) -> TargetError {
    TargetError::Syntax {
        file: file.to_owned(),
        line,
        expected: expected.to_owned(),
        found: found.to_owned(),
    }
}

fn points_of_csv(text: &str, file: &str) -> Result<TargetShape, TargetError> {
    let mut points = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line_number = i + 1;
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if points.is_empty()
            && fields
                .first()
                .is_some_and(|f| f.eq_ignore_ascii_case("point"))
        {
            continue;
        }
        let [point, x, y, z] = fields.as_slice() else {
            return Err(syntax(
                file,
                line_number,
                "4 fields `point,x,y,z`",
                &format!("{} field(s)", fields.len()),
            ));
        };
        let id: FeaturePointId = point.parse().map_err(|_| {
            syntax(
                file,
                line_number,
                "a feature point such as `2.1`",
                &format!("`{point}`"),
            )
        })?;
        let mut position = [0.0f32; 3];
        for (slot, text) in position.iter_mut().zip([x, y, z]) {
            *slot = text
                .parse::<f32>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    syntax(file, line_number, "a finite number", &format!("`{text}`"))
                })?;
        }
        points.push((id, position));
    }
    finish_points(points, file)
}

fn points_of_ron(text: &str, file: &str) -> Result<TargetShape, TargetError> {
    let map: BTreeMap<String, (f32, f32, f32)> = ron::from_str(text).map_err(|e| {
        syntax(
            file,
            e.span.start.line,
            "a map of feature points to positions, `{\"2.1\": (x, y, z), …}`",
            &e.code.to_string(),
        )
    })?;
    let mut points = Vec::new();
    for (point, (x, y, z)) in map {
        let id: FeaturePointId = point.parse().map_err(|_| {
            syntax(
                file,
                1,
                "a feature point such as `2.1`",
                &format!("`{point}`"),
            )
        })?;
        if ![x, y, z].iter().all(|v| v.is_finite()) {
            return Err(syntax(
                file,
                1,
                "finite coordinates",
                &format!("{point}: ({x}, {y}, {z})"),
            ));
        }
        points.push((id, [x, y, z]));
    }
    finish_points(points, file)
}

fn finish_points(
    points: Vec<(FeaturePointId, Vec3)>,
    file: &str,
) -> Result<TargetShape, TargetError> {
    if points.is_empty() {
        return Err(syntax(file, 1, "at least one feature point", "none"));
    }
    Ok(TargetShape::Points(points))
}
