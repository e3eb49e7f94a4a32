//! The real MakeHuman head through the OBJ loader.

use std::fs;

use xface_host::mesh::load_obj;
use xface_tests::shared_file;

#[test]
fn makehuman_head_keeps_file_order() {
    let Some(path) = shared_file("data/meshes/makehuman-head/anny_head_neutral.obj") else {
        return;
    };
    let obj = load_obj(&path).unwrap();
    let mesh = &obj.mesh;
    assert_eq!(mesh.positions.len(), 4418);
    assert_eq!(mesh.parts.len(), 1);
    assert_eq!(mesh.parts[0].triangles.len(), 8776);
    assert_eq!(
        mesh.parts[0].vertices.len(),
        4418,
        "every vertex is used by a face"
    );
    // Every position equals its own `v` line.
    let text = fs::read_to_string(&path).unwrap();
    let lines: Vec<[f32; 3]> = text
        .lines()
        .filter(|l| l.starts_with("v "))
        .map(|l| {
            let v: Vec<f32> = l
                .split_whitespace()
                .skip(1)
                .map(|t| t.parse().unwrap())
                .collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    assert_eq!(lines, mesh.positions);
    assert_eq!(
        mesh.parts[0].position(mesh, 0),
        Some([-0.3473, 7.3383, 1.4077])
    );
}

#[test]
fn a_morph_target_has_the_same_topology() {
    let Some(neutral) = shared_file("data/meshes/makehuman-head/anny_head_neutral.obj") else {
        return;
    };
    let Some(jaw) = shared_file("data/meshes/makehuman-head/anny_head_24_jawOpen.obj") else {
        return;
    };
    let (a, b) = (
        load_obj(&neutral).unwrap().mesh,
        load_obj(&jaw).unwrap().mesh,
    );
    assert_eq!(a.parts[0].triangles, b.parts[0].triangles);
    let moved = a
        .positions
        .iter()
        .zip(&b.positions)
        .filter(|(p, q)| p != q)
        .count();
    assert!(moved > 1000, "jawOpen moves {moved} vertices");
}
