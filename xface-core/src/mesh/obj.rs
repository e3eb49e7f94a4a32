//! Wavefront OBJ through `tobj`, with vertices kept in file order.
//!
//! `tobj` renumbers vertices in order of first use by the faces, per object. To map its output
//! back to the file's `v` lines, each `v` line is handed to `tobj` with its own file index in
//! the vertex-colour slot (`v x y z index 0 0`); every vertex `tobj` returns then carries the
//! line it came from. Real vertex colours are read here beforehand. The same pass checks each
//! `v` and `f` line, so a malformed line is reported with its line and column — `tobj` itself
//! only says which kind of line failed.

use std::io;
use std::path::Path;

use xface_plugin_api::Vec3;

use crate::diag::{Location, SyntaxError, Word, quoted, words};
use crate::limits::MAX_COORDINATE;

use super::{Material, Mesh, Part, Surface};

/// Why a mesh could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// The file could not be read.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The cause.
        source: io::Error,
    },
    /// A line of the file is malformed.
    #[error(transparent)]
    Syntax(#[from] SyntaxError),
    /// `tobj` rejected the file.
    #[error("{file}: {message}")]
    Obj {
        /// The file.
        file: String,
        /// `tobj`'s complaint.
        message: String,
    },
}

/// A loaded OBJ file, with what was wrong but not fatal (a missing material library).
#[derive(Clone, PartialEq, Debug)]
pub struct ObjFile {
    /// The geometry.
    pub mesh: Mesh,
    /// Problems that did not stop the load.
    pub warnings: Vec<String>,
}

/// Loads an OBJ file; material libraries and textures resolve against its folder.
pub fn load_obj(path: &Path) -> Result<ObjFile, MeshError> {
    let file = path.display().to_string();
    let text = crate::files::read_input_text(path).map_err(|source| MeshError::Io {
        file: file.clone(),
        source,
    })?;
    parse_obj(&text, &file, path.parent().unwrap_or(Path::new(".")))
}

/// Parses OBJ text; `file` names it in messages, `folder` is where its material libraries are.
pub fn parse_obj(text: &str, file: &str, folder: &Path) -> Result<ObjFile, MeshError> {
    let prepared = prepare(text, file)?;
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    // Material libraries are inputs too: read with the same bounds (no device, no endless file).
    let (models, materials) = tobj::load_obj_buf(&mut prepared.text.as_bytes(), &options, |mtl| {
        match crate::files::read_input_text(&folder.join(mtl)) {
            Ok(text) => tobj::load_mtl_buf(&mut text.as_bytes()),
            Err(_) => Err(tobj::LoadError::OpenFileFailed),
        }
    })
    .map_err(|e| MeshError::Obj {
        file: file.to_owned(),
        message: e.to_string(),
    })?;

    let mut warnings = Vec::new();
    let materials = match materials {
        Ok(list) => list
            .into_iter()
            .map(|m| Material {
                name: m.name,
                diffuse: m.diffuse,
                diffuse_texture: m.diffuse_texture.map(|t| folder.join(t)),
            })
            .collect(),
        Err(e) => {
            warnings.push(format!("{file}: material library not loaded: {e}"));
            Vec::new()
        }
    };
    for material in &materials {
        if let Some(texture) = material.diffuse_texture.as_ref().filter(|t| !t.exists()) {
            warnings.push(format!(
                "{file}: material `{}`: texture {} not found",
                material.name,
                texture.display()
            ));
        }
    }

    let parts = build_parts(&models);
    let colors = prepared.has_colors.then_some(prepared.colors);
    Ok(ObjFile {
        mesh: Mesh {
            positions: prepared.positions,
            colors,
            parts,
            materials,
        },
        warnings,
    })
}

/// A mesh as OBJ text at `positions` (one per mesh vertex): an `o` block per part, vertex
/// colours when the mesh has them. Vertices are written in mesh order, so reading the text back
/// gives the same numbering.
pub fn to_obj(mesh: &Mesh, positions: &[Vec3], comment: &str) -> String {
    let mut out = String::new();
    for line in comment.lines() {
        out.push_str(&format!("# {line}\n"));
    }
    let mut written = 0;
    for part in &mesh.parts {
        out.push_str(&format!("o {}\n", part.name));
        let first = written;
        for &v in part.vertices.iter().filter(|&&v| v as usize >= first) {
            let p = positions[v as usize];
            out.push_str(&format!("v {} {} {}", p[0], p[1], p[2]));
            if let Some(c) = mesh.colors.as_ref().and_then(|c| c.get(v as usize)) {
                out.push_str(&format!(" {} {} {}", c[0], c[1], c[2]));
            }
            out.push('\n');
            written = written.max(v as usize + 1);
        }
        for t in &part.triangles {
            let [a, b, c] = t.map(|l| part.vertices[l as usize] + 1);
            out.push_str(&format!("f {a} {b} {c}\n"));
        }
    }
    out
}

/// The OBJ text `original` with its `v` lines, in order, moved to `positions` (vertex colours
/// kept); every other line is kept as it is, so the result diffs against the original. Vertex
/// normals (`vn`) are left as they were.
pub fn with_positions(original: &str, positions: &[Vec3]) -> String {
    let mut out = String::with_capacity(original.len());
    let mut next = positions.iter();
    for line in original.lines() {
        let fields: Vec<&str> = line.split_whitespace().collect();
        match (fields.first(), fields.len()) {
            (Some(&"v"), 4..) => {
                let p = next.next().copied().unwrap_or([f32::NAN; 3]);
                out.push_str(&format!("v {} {} {}", p[0], p[1], p[2]));
                if fields.len() == 7 {
                    out.push_str(&format!(" {} {} {}", fields[4], fields[5], fields[6]));
                }
            }
            _ => out.push_str(line),
        }
        out.push('\n');
    }
    out
}

struct Prepared {
    text: String,
    positions: Vec<[f32; 3]>,
    colors: Vec<[f32; 3]>,
    has_colors: bool,
}

/// Checks `v` and `f` lines, records positions and colours in file order, and tags each `v`
/// line with its index for `tobj`.
fn prepare(text: &str, file: &str) -> Result<Prepared, SyntaxError> {
    let mut out = Prepared {
        text: String::with_capacity(text.len() + text.len() / 4),
        positions: Vec::new(),
        colors: Vec::new(),
        has_colors: false,
    };
    let (mut texcoords, mut normals) = (0usize, 0usize);
    for (number, line) in text.lines().enumerate() {
        let at = |word: &Word| Location::new(file, number + 1, word.column);
        let fields: Vec<Word> = words(line).collect();
        match fields.first().map(|w| w.text) {
            Some("v") => {
                let (position, color) = vertex(&fields, &at, number + 1, file)?;
                let index = out.positions.len();
                out.text.push_str(&format!(
                    "v {} {} {} {index} 0 0\n",
                    position[0], position[1], position[2]
                ));
                out.positions.push(position);
                out.has_colors |= color.is_some();
                out.colors.push(color.unwrap_or([1.0; 3]));
                continue;
            }
            Some("vt") => texcoords += 1,
            Some("vn") => normals += 1,
            Some("f") => face(&fields, &at, [out.positions.len(), texcoords, normals])?,
            _ => {}
        }
        out.text.push_str(line);
        out.text.push('\n');
    }
    Ok(out)
}

fn vertex(
    fields: &[Word],
    at: &impl Fn(&Word) -> Location,
    line: usize,
    file: &str,
) -> Result<([f32; 3], Option<[f32; 3]>), SyntaxError> {
    let shape = "`v x y z`, `v x y z w` or `v x y z r g b`";
    if !matches!(fields.len(), 4 | 5 | 7) {
        let column = fields
            .get(7)
            .map_or_else(|| fields[fields.len() - 1].end_column(), |w| w.column);
        let found = format!("{} numbers", fields.len() - 1);
        return Err(SyntaxError::new(
            Location::new(file, line, column),
            shape,
            found,
        ));
    }
    let number = |word: &Word, what: &str| match word.text.parse::<f32>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(SyntaxError::new(
            at(word),
            format!("a number ({what})"),
            quoted(word.text),
        )),
    };
    let mut position = [
        number(&fields[1], "x")?,
        number(&fields[2], "y")?,
        number(&fields[3], "z")?,
    ];
    match fields.len() {
        5 => {
            let w = number(&fields[4], "w")?;
            if w == 0.0 {
                return Err(SyntaxError::new(
                    at(&fields[4]),
                    "a w other than 0",
                    quoted(fields[4].text),
                ));
            }
            position.iter_mut().for_each(|c| *c /= w);
            check_position(position, at(&fields[4]), &fields[1..5])?;
            Ok((position, None))
        }
        7 => {
            check_position(position, at(&fields[1]), &fields[1..4])?;
            let color = [
                number(&fields[4], "red")?,
                number(&fields[5], "green")?,
                number(&fields[6], "blue")?,
            ];
            Ok((position, Some(color)))
        }
        _ => {
            check_position(position, at(&fields[1]), &fields[1..4])?;
            Ok((position, None))
        }
    }
}

/// Fails when a vertex lies farther than [`MAX_COORDINATE`] from the origin on any axis (or is
/// not finite, which dividing by a tiny `w` can make it).
fn check_position(position: [f32; 3], at: Location, fields: &[Word]) -> Result<(), SyntaxError> {
    if position
        .iter()
        .all(|c| c.is_finite() && c.abs() <= MAX_COORDINATE)
    {
        return Ok(());
    }
    let written: Vec<&str> = fields.iter().map(|w| w.text).collect();
    Err(SyntaxError::new(
        at,
        format!(
            "a vertex within {MAX_COORDINATE:e} of the origin on every axis (limits::MAX_COORDINATE)"
        ),
        format!(
            "{} = ({}, {}, {})",
            written.join(" "),
            position[0],
            position[1],
            position[2]
        ),
    ))
}

/// Checks that every corner of a face refers to a vertex, texture coordinate and normal that
/// exist (OBJ indices count from 1; negative ones count back from the last).
fn face(
    fields: &[Word],
    at: &impl Fn(&Word) -> Location,
    counts: [usize; 3],
) -> Result<(), SyntaxError> {
    if fields.len() < 4 {
        let last = &fields[fields.len() - 1];
        let mut location = at(last);
        location.column = last.end_column();
        let found = format!("{} corners", fields.len() - 1);
        return Err(SyntaxError::new(
            location,
            "a face of at least 3 corners",
            found,
        ));
    }
    const WHAT: [&str; 3] = ["vertex", "texture coordinate", "normal"];
    for corner in &fields[1..] {
        let parts: Vec<&str> = corner.text.split('/').collect();
        if parts.len() > 3 || parts[0].is_empty() {
            return Err(SyntaxError::new(
                at(corner),
                "a corner `v`, `v/vt`, `v//vn` or `v/vt/vn`",
                quoted(corner.text),
            ));
        }
        for (slot, text) in parts.iter().enumerate().filter(|(_, t)| !t.is_empty()) {
            let count = counts[slot] as i64;
            let valid = text
                .parse::<i64>()
                .ok()
                .is_some_and(|i| (1..=count).contains(&i) || (-count..=-1).contains(&i));
            if !valid {
                let expected = if count == 0 {
                    format!(
                        "a {} index, but none is defined before this line",
                        WHAT[slot]
                    )
                } else {
                    format!(
                        "a {} index from 1 to {count} (or -1 to -{count})",
                        WHAT[slot]
                    )
                };
                return Err(SyntaxError::new(at(corner), expected, quoted(corner.text)));
            }
        }
    }
    Ok(())
}

/// Merges `tobj`'s models into parts by name, mapping every vertex back to its `v` line.
fn build_parts(models: &[tobj::Model]) -> Vec<Part> {
    struct Builder {
        name: String,
        triangles: Vec<[u32; 3]>,
        uvs: Vec<[f32; 2]>,
        any_uvs: bool,
        surfaces: Vec<Surface>,
    }
    let mut builders: Vec<Builder> = Vec::new();
    for model in models {
        let name = match model.name.as_str() {
            "unnamed_object" => super::UNNAMED_PART,
            name => name,
        };
        let slot = match builders.iter().position(|b| b.name == name) {
            Some(i) => i,
            None => {
                builders.push(Builder {
                    name: name.to_owned(),
                    triangles: Vec::new(),
                    uvs: Vec::new(),
                    any_uvs: false,
                    surfaces: Vec::new(),
                });
                builders.len() - 1
            }
        };
        let builder = &mut builders[slot];
        let mesh = &model.mesh;
        // The colour slot carries the `v` line index (see the module docs).
        let line_of = |render_vertex: u32| mesh.vertex_color[3 * render_vertex as usize] as u32;
        let first = builder.triangles.len();
        for corners in mesh.indices.chunks_exact(3) {
            builder.triangles.push([
                line_of(corners[0]),
                line_of(corners[1]),
                line_of(corners[2]),
            ]);
            for &corner in corners {
                let uv = mesh
                    .texcoords
                    .get(2 * corner as usize..2 * corner as usize + 2);
                builder.any_uvs |= uv.is_some();
                builder.uvs.push(uv.map_or([0.0, 0.0], |uv| [uv[0], uv[1]]));
            }
        }
        let count = builder.triangles.len() - first;
        builder.surfaces.push(Surface {
            material: mesh.material_id,
            first,
            count,
        });
    }
    builders
        .into_iter()
        .map(|b| {
            let mut vertices: Vec<u32> = b.triangles.iter().flatten().copied().collect();
            vertices.sort_unstable();
            vertices.dedup();
            let local = |global: u32| vertices.binary_search(&global).map_or(0, |i| i as u32);
            let triangles = b
                .triangles
                .iter()
                .map(|t| [local(t[0]), local(t[1]), local(t[2])])
                .collect();
            Part {
                name: b.name,
                triangles,
                corner_uvs: b.any_uvs.then_some(b.uvs),
                surfaces: b.surfaces,
                vertices,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<ObjFile, MeshError> {
        parse_obj(text, "t.obj", Path::new("."))
    }

    #[test]
    fn keeps_file_order_when_faces_use_vertices_out_of_order() {
        // The faces use v4, v2, v3, v1 first: tobj alone would call v4 "vertex 0".
        let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 4 2 3\nf 4 1 2\n";
        let obj = parse(text).unwrap();
        let mesh = &obj.mesh;
        assert_eq!(mesh.positions[3], [0.0, 1.0, 0.0]);
        let part = &mesh.parts[0];
        assert_eq!(part.name, "default");
        assert_eq!(part.vertices, [0, 1, 2, 3]);
        assert_eq!(part.triangles, [[3, 1, 2], [3, 0, 1]]);
        assert_eq!(part.position(mesh, 3), Some([0.0, 1.0, 0.0]));
    }

    #[test]
    fn parts_have_local_indices_in_file_order() {
        let text = "o a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 3 1 2\no b\nv 5 5 5\nv 6 5 5\nv 5 6 5\nv 9 9 9\nf -1 -3 -4\nvt 0 0\nvt 1 1\ng a\nf 1/1 2/2 3/1\n";
        let obj = parse(text).unwrap();
        let mesh = &obj.mesh;
        let names: Vec<&str> = mesh.parts.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["a", "b"]);
        let b = mesh.part("b").unwrap();
        assert_eq!(b.vertices, [3, 4, 6]);
        assert_eq!(b.triangles, [[2, 1, 0]]);
        assert_eq!(b.position(mesh, 2), Some([9.0, 9.0, 9.0]));
        let a = mesh.part("a").unwrap();
        assert_eq!(a.triangles.len(), 2, "the second `a` block joins the first");
        assert_eq!(a.surfaces.len(), 2);
        let uvs = a.corner_uvs.as_ref().unwrap();
        assert_eq!(uvs[3..6], [[0.0, 0.0], [1.0, 1.0], [0.0, 0.0]]);
    }

    #[test]
    fn polygons_are_triangulated_and_colours_kept() {
        let text = "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nv 0 1 0 1 1 1\nf 1 2 3 4\n";
        let obj = parse(text).unwrap();
        assert_eq!(obj.mesh.parts[0].triangles.len(), 2);
        assert_eq!(obj.mesh.colors.as_ref().unwrap()[1], [0.0, 1.0, 0.0]);
    }

    #[test]
    fn positions_are_written_back_in_file_order() {
        let text = "# header\nv 0 0 0\nv 1 0 0 0.5 0.5 0.5\nv 1 1 0\nvt 0 0\nf 3 1 2\n";
        let moved = with_positions(text, &[[0.0, -1.5, 0.0], [1.0, 0.0, 2.0], [1.0, 1.0, 0.25]]);
        assert_eq!(
            moved,
            "# header\nv 0 -1.5 0\nv 1 0 2 0.5 0.5 0.5\nv 1 1 0.25\nvt 0 0\nf 3 1 2\n"
        );
        let again = parse("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 3 1 2\n").unwrap().mesh;
        let reread = parse(&with_positions(
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 3 1 2\n",
            &again.positions,
        ))
        .unwrap()
        .mesh;
        assert_eq!(reread, again);
    }

    #[test]
    fn bad_lines_are_located() {
        let err = |text: &str| parse(text).unwrap_err().to_string();
        assert_eq!(
            err("v 0 0 0\nv 1 x 0\n"),
            "t.obj:2:5: expected a number (y), found `x`"
        );
        assert_eq!(
            err("v 0 0\n"),
            "t.obj:1:6: expected `v x y z`, `v x y z w` or `v x y z r g b`, found 2 numbers"
        );
        assert_eq!(
            err("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 4\n"),
            "t.obj:4:7: expected a vertex index from 1 to 3 (or -1 to -3), found `4`"
        );
        assert_eq!(
            err("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1/1 2 3\n"),
            "t.obj:4:3: expected a texture coordinate index, but none is defined before this line, found `1/1`"
        );
        assert_eq!(
            err("v 0 0 0\nf 1 1\n"),
            "t.obj:2:6: expected a face of at least 3 corners, found 2 corners"
        );
    }

    #[test]
    fn materials_and_textures_are_recorded() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("face.mtl"),
            "newmtl skin\nKd 0.8 0.6 0.5\nmap_Kd skin.png\nnewmtl eye\nKd 1 1 1\n",
        )
        .unwrap();
        std::fs::write(dir.path().join("skin.png"), b"not really a png").unwrap();
        let text = "mtllib face.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nusemtl skin\nf 1 2 3\nusemtl eye\nf 2 4 3\n";
        std::fs::write(dir.path().join("face.obj"), text).unwrap();
        let obj = load_obj(&dir.path().join("face.obj")).unwrap();
        assert!(obj.warnings.is_empty(), "{:?}", obj.warnings);
        let mesh = &obj.mesh;
        let skin = mesh
            .materials
            .iter()
            .position(|m| m.name == "skin")
            .unwrap();
        assert_eq!(mesh.materials[skin].diffuse, Some([0.8, 0.6, 0.5]));
        assert_eq!(
            mesh.materials[skin].diffuse_texture,
            Some(dir.path().join("skin.png"))
        );
        let surfaces: Vec<(Option<&str>, usize)> = mesh.parts[0]
            .surfaces
            .iter()
            .map(|s| (s.material.map(|m| mesh.materials[m].name.as_str()), s.count))
            .collect();
        assert_eq!(surfaces, [(Some("skin"), 1), (Some("eye"), 1)]);
    }

    #[test]
    fn a_missing_texture_is_a_warning() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("face.mtl"),
            "newmtl skin\nmap_Kd gone.png\n",
        )
        .unwrap();
        let text = "mtllib face.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl skin\nf 1 2 3\n";
        let obj = parse_obj(text, "face.obj", dir.path()).unwrap();
        assert_eq!(obj.warnings.len(), 1);
        assert!(
            obj.warnings[0].starts_with("face.obj: material `skin`: texture "),
            "{}",
            obj.warnings[0]
        );
        assert!(
            obj.warnings[0].ends_with("gone.png not found"),
            "{}",
            obj.warnings[0]
        );
    }

    #[test]
    fn a_missing_material_library_is_a_warning() {
        let obj = parse("mtllib nowhere.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        assert_eq!(obj.warnings.len(), 1);
        assert!(
            obj.warnings[0].starts_with("t.obj: material library not loaded"),
            "{}",
            obj.warnings[0]
        );
    }
}
