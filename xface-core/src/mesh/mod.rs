//! Face meshes: positions in file order, split into named parts.
//!
//! **Invariant:** vertex numbering is the mesh file's own. [`Mesh::positions`] holds every `v`
//! line in file order; a part's local index `i` is its `i`-th vertex in that order. Users,
//! Blender, MeshLab and Xface's `.fdp` files count vertices this way, so a feature point
//! written as "vertex 2395" means the same vertex here as in the tool that picked it.

mod obj;

use std::cmp::{Ordering, Reverse};
use std::collections::{BTreeSet, BinaryHeap};
use std::path::PathBuf;

pub use obj::{MeshError, ObjFile, load_obj, parse_obj, to_obj, with_positions};

/// A mesh file's geometry.
#[derive(Clone, PartialEq, Debug, Default)]
pub struct Mesh {
    /// Every vertex of the file, in file order.
    pub positions: Vec<[f32; 3]>,
    /// Vertex colours, when the file gives them (`v x y z r g b`), in file order.
    pub colors: Option<Vec<[f32; 3]>>,
    /// The file's parts (OBJ objects and groups), in order of first appearance.
    pub parts: Vec<Part>,
    /// Materials from the file's material libraries.
    pub materials: Vec<Material>,
}

/// A named part of a mesh: some triangles and the vertices they use.
#[derive(Clone, PartialEq, Debug, Default)]
pub struct Part {
    /// The OBJ object or group name ([`UNNAMED_PART`] for faces before any `o`/`g` line).
    pub name: String,
    /// The mesh vertices the part uses, as indices into [`Mesh::positions`], ascending: entry
    /// `i` is the part's local vertex `i`.
    pub vertices: Vec<u32>,
    /// Triangles as local vertex indices.
    pub triangles: Vec<[u32; 3]>,
    /// Texture coordinates of each triangle corner (three per triangle), when the file has them.
    pub corner_uvs: Option<Vec<[f32; 2]>>,
    /// Runs of triangles that share a material.
    pub surfaces: Vec<Surface>,
}

/// Triangles `first..first + count` of a part, drawn with one material.
#[derive(Clone, PartialEq, Eq, Debug)]
pub struct Surface {
    /// Index into [`Mesh::materials`], if the triangles name one that was found.
    pub material: Option<usize>,
    /// First triangle.
    pub first: usize,
    /// Number of triangles.
    pub count: usize,
}

/// A material of an OBJ material library.
#[derive(Clone, PartialEq, Debug)]
pub struct Material {
    /// Its name (`newmtl`).
    pub name: String,
    /// Diffuse colour (`Kd`), if given.
    pub diffuse: Option<[f32; 3]>,
    /// Diffuse texture (`map_Kd`), resolved against the mesh file's folder.
    pub diffuse_texture: Option<PathBuf>,
}

/// The name of an OBJ's faces before any `o`/`g` line.
pub const UNNAMED_PART: &str = "default";
/// What the original Xface calls [`UNNAMED_PART`] (its OBJ loader's name, which its `.fdp`
/// files use): accepted for it wherever a config names a part.
pub const XFACE_UNNAMED_PART: &str = "base_mesh";

/// Whether two part names name the same part: equal, or one the unnamed part and the other
/// Xface's name for it.
pub fn same_part(a: &str, b: &str) -> bool {
    let unnamed = |n: &str| n == UNNAMED_PART || n == XFACE_UNNAMED_PART;
    a == b || (unnamed(a) && unnamed(b))
}

impl Mesh {
    /// The part with this name (`base_mesh` is the unnamed part, as Xface names it).
    pub fn part(&self, name: &str) -> Option<&Part> {
        self.parts.iter().find(|p| p.answers_to(name))
    }
}

impl Part {
    /// Whether a config naming `name` means this part: its own name, or Xface's name of the
    /// unnamed part.
    pub fn answers_to(&self, name: &str) -> bool {
        same_part(&self.name, name)
    }

    /// Rest position of local vertex `local` in `mesh`.
    pub fn position(&self, mesh: &Mesh, local: u32) -> Option<[f32; 3]> {
        let global = *self.vertices.get(local as usize)?;
        mesh.positions.get(global as usize).copied()
    }

    /// The local index of a mesh vertex, if the part uses it.
    pub fn local_index(&self, global: u32) -> Option<u32> {
        self.vertices.binary_search(&global).ok().map(|i| i as u32)
    }

    /// Local vertices within Euclidean distance `radius` of local vertex `center`, ascending.
    pub fn within_radius(&self, mesh: &Mesh, center: u32, radius: f32) -> Vec<u32> {
        let Some(c) = self.position(mesh, center) else {
            return Vec::new();
        };
        (0..self.vertices.len() as u32)
            .filter(|&v| {
                self.position(mesh, v)
                    .is_some_and(|p| distance(p, c) <= radius)
            })
            .collect()
    }

    /// Local vertices whose shortest path to local vertex `center` along the part's edges is at
    /// most `limit`, ascending.
    pub fn within_geodesic(&self, mesh: &Mesh, center: u32, limit: f32) -> Vec<u32> {
        let (distances, _) = self.shortest_paths(mesh, center, limit);
        (0..distances.len() as u32)
            .filter(|&v| distances[v as usize] <= limit)
            .collect()
    }

    /// Shortest paths along the part's edges from local vertex `center`, as far as `limit`: each
    /// local vertex's distance (infinite past the limit) and the vertex before it on its path
    /// (itself for the centre and the vertices not reached).
    pub fn shortest_paths(&self, mesh: &Mesh, center: u32, limit: f32) -> (Vec<f32>, Vec<u32>) {
        let count = self.vertices.len();
        let mut best = vec![f32::INFINITY; count];
        let mut previous: Vec<u32> = (0..count as u32).collect();
        if center as usize >= count {
            return (best, previous);
        }
        let neighbours = self.neighbours(mesh);
        let mut queue = BinaryHeap::new();
        best[center as usize] = 0.0;
        queue.push(Reverse((OrderedDistance(0.0), center)));
        while let Some(Reverse((OrderedDistance(d), v))) = queue.pop() {
            if d > best[v as usize] {
                continue;
            }
            for &(next, length) in neighbours.of(v) {
                let through = d + length;
                if through <= limit && through < best[next as usize] {
                    best[next as usize] = through;
                    previous[next as usize] = v;
                    queue.push(Reverse((OrderedDistance(through), next)));
                }
            }
        }
        (best, previous)
    }

    /// Local vertices that `target` (a mesh of the same vertices) moves by at least
    /// `fraction` of the largest motion among the part's vertices, ascending.
    pub fn moved_by(&self, rest: &Mesh, target: &Mesh, fraction: f32) -> Vec<u32> {
        let motion: Vec<f32> = self
            .vertices
            .iter()
            .map(|&g| {
                match (
                    rest.positions.get(g as usize),
                    target.positions.get(g as usize),
                ) {
                    (Some(&a), Some(&b)) => distance(a, b),
                    _ => 0.0,
                }
            })
            .collect();
        let largest = motion.iter().copied().fold(0.0, f32::max);
        if largest == 0.0 {
            return Vec::new();
        }
        (0..motion.len() as u32)
            .filter(|&v| motion[v as usize] >= fraction * largest)
            .collect()
    }

    /// Each local vertex's neighbours along the triangles' edges, with the edges' lengths at
    /// the rest positions of `mesh`. Built straight from the triangles (an edge between two
    /// triangles is listed twice, which a shortest-path search does not mind): sorting the
    /// unique [`Part::edges`] for every search took most of a face's load time, its geodesic
    /// zones searching a 4,000-vertex skin once per feature point.
    fn neighbours(&self, mesh: &Mesh) -> Neighbours {
        let count = self.vertices.len();
        let edges = || {
            self.triangles
                .iter()
                .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
                .filter_map(|(a, b)| {
                    let (pa, pb) = (self.position(mesh, a)?, self.position(mesh, b)?);
                    Some((a, b, distance(pa, pb)))
                })
        };
        let mut starts = vec![0u32; count + 1];
        for (a, b, _) in edges() {
            starts[a as usize + 1] += 1;
            starts[b as usize + 1] += 1;
        }
        for v in 0..count {
            starts[v + 1] += starts[v];
        }
        let mut filled = starts.clone();
        let mut list = vec![(0u32, 0.0f32); starts[count] as usize];
        for (a, b, length) in edges() {
            for (from, to) in [(a, b), (b, a)] {
                list[filled[from as usize] as usize] = (to, length);
                filled[from as usize] += 1;
            }
        }
        Neighbours { starts, list }
    }

    /// The part's edges as pairs of local indices, each once, smaller index first.
    pub fn edges(&self) -> BTreeSet<(u32, u32)> {
        self.triangles
            .iter()
            .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
            .map(|(a, b)| (a.min(b), a.max(b)))
            .collect()
    }
}

/// A part's vertex adjacency in one block: vertex `v`'s neighbours are
/// `list[starts[v]..starts[v + 1]]`, each with the edge's length.
struct Neighbours {
    starts: Vec<u32>,
    list: Vec<(u32, f32)>,
}

impl Neighbours {
    fn of(&self, v: u32) -> &[(u32, f32)] {
        let v = v as usize;
        &self.list[self.starts[v] as usize..self.starts[v + 1] as usize]
    }
}

/// Euclidean distance between two points.
pub fn distance(a: [f32; 3], b: [f32; 3]) -> f32 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}

/// A non-NaN distance with a total order, for the geodesic search's heap.
#[derive(Clone, Copy, PartialEq, Debug)]
struct OrderedDistance(f32);

impl Eq for OrderedDistance {}

impl PartialOrd for OrderedDistance {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for OrderedDistance {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.total_cmp(&other.0)
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;

    /// A strip of four unit squares along x: vertices 0..=4 on y=0, 5..=9 on y=1.
    fn strip() -> Mesh {
        let mut text = String::new();
        for y in 0..2 {
            for x in 0..5 {
                text.push_str(&format!("v {x} {y} 0\n"));
            }
        }
        for x in 1..5 {
            text.push_str(&format!(
                "f {} {} {}\nf {} {} {}\n",
                x,
                x + 1,
                x + 6,
                x,
                x + 6,
                x + 5
            ));
        }
        parse_obj(&text, "strip.obj", Path::new(".")).unwrap().mesh
    }

    #[test]
    fn radius_zone_is_euclidean() {
        let mesh = strip();
        let part = &mesh.parts[0];
        assert_eq!(part.within_radius(&mesh, 0, 1.0), [0, 1, 5]);
        assert_eq!(part.within_radius(&mesh, 0, 1.5), [0, 1, 5, 6]);
    }

    #[test]
    fn geodesic_zone_follows_edges() {
        let mesh = strip();
        let part = &mesh.parts[0];
        // Vertex 7 (x=2, y=1) is sqrt(5) = 2.24 away in a straight line, but 1 + sqrt(2) = 2.41
        // along the edges (the diagonals run from (x, 0) to (x+1, 1)).
        assert_eq!(part.within_radius(&mesh, 0, 2.3), [0, 1, 2, 5, 6, 7]);
        assert_eq!(part.within_geodesic(&mesh, 0, 2.3), [0, 1, 2, 5, 6]);
        assert_eq!(part.within_geodesic(&mesh, 0, 2.5), [0, 1, 2, 5, 6, 7]);
        assert_eq!(
            part.edges().len(),
            17,
            "4 + 4 along x, 5 across, 4 diagonals"
        );
    }
}
