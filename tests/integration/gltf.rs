//! `xface export` to glTF, read back with the `gltf` crate and checked against `xface deform`,
//! the Khronos validator and Blender.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use glam::{Mat4, Quat, Vec3};
use gltf::animation::util::{MorphTargetWeights, ReadOutputs, Rotations};
use std::sync::Arc;

use xface_host::animation::fap_stream::{Sampling, open_fap};
use xface_host::animation::sampling::Sampler;
use xface_host::config::DeformerChoice;
use xface_host::face::{LoadOptions, open_face};
use xface_host::plugin_api::{BoundDeformer, Deformer, DeformerError, PluginInfo, Region};
use xface_host::plugins::{Origin, Registry};
use xface_tests::{exclusive, shared_file, skip, workspace, xface};

/// What the export must reproduce: 1e-5 of the face's size (its bounding box's diagonal).
const TOLERANCE: f32 = 1e-5;

fn makehuman_config() -> Option<PathBuf> {
    shared_file("data/meshes/makehuman-head/anny_head_neutral.obj")?;
    Some(workspace().join("tests/data/makehuman-head.face.ron"))
}

/// Runs `xface ARGS` in `dir`, panicking with its output when it fails; returns its stdout.
fn run(args: &[&str], dir: &Path) -> String {
    let (ok, stdout, stderr) = xface(args, dir).parts();
    assert!(ok, "xface {args:?} failed:\n{stdout}\n{stderr}");
    stdout
}

/// A glb read back: every vertex of every mesh node, evaluated at a frame of its animation.
struct Document {
    document: gltf::Document,
    buffers: Vec<gltf::buffer::Data>,
}

impl Document {
    fn read(path: &Path) -> Document {
        let (document, buffers, _images) =
            gltf::import(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        Document { document, buffers }
    }

    fn data<'s>(&'s self) -> impl Fn(gltf::Buffer<'_>) -> Option<&'s [u8]> + Clone + 's {
        move |buffer: gltf::Buffer<'_>| self.buffers.get(buffer.index()).map(|d| &d.0[..])
    }

    /// The value of each animated node property at keyframe `k`: rotations and weights.
    fn keyframe(&self, k: usize) -> (HashMap<usize, Quat>, HashMap<usize, Vec<f32>>) {
        let (mut turns, mut weights) = (HashMap::new(), HashMap::new());
        for animation in self.document.animations() {
            for channel in animation.channels() {
                let node = channel.target().node().index();
                let reader = channel.reader(self.data());
                match reader.read_outputs().expect("outputs") {
                    ReadOutputs::Rotations(Rotations::F32(mut values)) => {
                        turns.insert(node, Quat::from_array(values.nth(k).expect("keyframe")));
                    }
                    ReadOutputs::MorphTargetWeights(MorphTargetWeights::F32(values)) => {
                        let all: Vec<f32> = values.collect();
                        let keys = reader.read_inputs().expect("inputs").count();
                        let per_key = all.len() / keys;
                        weights.insert(node, all[k * per_key..(k + 1) * per_key].to_vec());
                    }
                    other => panic!(
                        "an output we do not write: {:?}",
                        std::mem::discriminant(&other)
                    ),
                }
            }
        }
        (turns, weights)
    }

    /// Each face vertex's position at keyframe `k` (`None`: without animation, at rest).
    fn evaluate(&self, k: Option<usize>) -> HashMap<u32, Vec3> {
        let (turns, weights) = k.map(|k| self.keyframe(k)).unwrap_or_default();
        let mut out = HashMap::new();
        let scene = self.document.default_scene().expect("a scene");
        for node in scene.nodes() {
            self.visit(node, Mat4::IDENTITY, &turns, &weights, &mut out);
        }
        out
    }

    fn visit(
        &self,
        node: gltf::Node<'_>,
        parent: Mat4,
        turns: &HashMap<usize, Quat>,
        weights: &HashMap<usize, Vec<f32>>,
        out: &mut HashMap<u32, Vec3>,
    ) {
        let (translation, rotation, scale) = node.transform().decomposed();
        let rotation = turns
            .get(&node.index())
            .copied()
            .unwrap_or(Quat::from_array(rotation));
        let local = Mat4::from_scale_rotation_translation(
            Vec3::from(scale),
            rotation,
            Vec3::from(translation),
        );
        let world = parent * local;
        if let Some(mesh) = node.mesh() {
            let defaults = mesh.weights().map(<[f32]>::to_vec).unwrap_or_default();
            let w = weights.get(&node.index()).unwrap_or(&defaults);
            for primitive in mesh.primitives() {
                let reader = primitive.reader(self.data());
                let mut positions: Vec<Vec3> = reader
                    .read_positions()
                    .expect("positions")
                    .map(Vec3::from)
                    .collect();
                for (target, &weight) in reader.read_morph_targets().zip(w) {
                    let deltas = target.0.expect("morph positions");
                    for (p, d) in positions.iter_mut().zip(deltas) {
                        *p += weight * Vec3::from(d);
                    }
                }
                let vertices = primitive
                    .get(&gltf::Semantic::Extras("XFACE_VERTEX".into()))
                    .expect("the _XFACE_VERTEX attribute");
                let vertices =
                    gltf::accessor::Iter::<f32>::new(vertices, self.data()).expect("read");
                for (p, v) in positions.iter().zip(vertices) {
                    out.insert(v as u32, world.transform_point3(*p));
                }
            }
        }
        for child in node.children() {
            self.visit(child, world, turns, weights, out);
        }
    }
}

/// The `v` lines of `xface deform`'s OBJ files, in order: the face's vertices.
fn obj_vertices(files: &[PathBuf]) -> Vec<Vec3> {
    files
        .iter()
        .flat_map(|file| {
            let text =
                std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
            text.lines()
                .filter_map(|line| line.strip_prefix("v "))
                .map(|rest| {
                    let c: Vec<f32> = rest
                        .split_whitespace()
                        .take(3)
                        .map(|c| c.parse().unwrap())
                        .collect();
                    Vec3::new(c[0], c[1], c[2])
                })
                .collect::<Vec<_>>()
        })
        .collect()
}

/// Runs `xface deform ARGS -o STEM.obj`; returns the OBJ files it wrote, in the face's mesh
/// order (one, or `STEM.<mesh>.obj` per mesh), as it prints them: `wrote A, B: …`.
fn deformed(dir: &Path, args: &[&str], stem: &str) -> Vec<PathBuf> {
    let output = format!("{stem}.obj");
    let mut all = args.to_vec();
    all.extend(["-o", &output]);
    let printed = run(&all, dir);
    let files = printed
        .strip_prefix("wrote ")
        .and_then(|rest| rest.split_once(": "))
        .unwrap_or_else(|| panic!("unexpected output: {printed}"))
        .0;
    files.split(", ").map(|f| dir.join(f)).collect()
}

fn size(points: &[Vec3]) -> f32 {
    let lo = points
        .iter()
        .copied()
        .fold(Vec3::splat(f32::INFINITY), Vec3::min);
    let hi = points
        .iter()
        .copied()
        .fold(Vec3::splat(f32::NEG_INFINITY), Vec3::max);
    (hi - lo).length()
}

/// The glb at keyframe `k` against `xface deform --frame k`: the largest difference, as a
/// fraction of the face's size, and how many face vertices the glb holds.
fn largest_difference(glb: &Document, expected: &[Vec3], k: usize) -> (f32, usize) {
    let got = glb.evaluate(Some(k));
    let size = size(expected);
    let largest = got
        .iter()
        .map(|(&v, p)| (*p - expected[v as usize]).length())
        .fold(0.0f32, f32::max);
    (largest / size, got.len())
}

/// Exports `face` playing `fap` under `deformer` and checks frames `ks` against `xface deform`.
fn check_exact(face: Option<&Path>, fap: &Path, deformer: &str, ks: &[usize]) -> String {
    check_exact_with(&[], face, fap, deformer, ks)
}

/// [`check_exact`] with `global` arguments before the command (`--plugin LIB`).
fn check_exact_with(
    global: &[&str],
    face: Option<&Path>,
    fap: &Path,
    deformer: &str,
    ks: &[usize],
) -> String {
    let dir = tempfile::tempdir().unwrap();
    let mut common: Vec<String> = vec![
        "--fap".into(),
        fap.display().to_string(),
        "--deformer".into(),
        deformer.into(),
    ];
    if let Some(face) = face {
        common.extend(["--face".into(), face.display().to_string()]);
    }
    let common: Vec<&str> = common.iter().map(String::as_str).collect();
    let mut export = global.to_vec();
    export.push("export");
    export.extend(&common);
    export.extend(["-o", "face.glb"]);
    let printed = run(&export, dir.path());
    let glb = Document::read(&dir.path().join("face.glb"));
    for &k in ks {
        let frame = k.to_string();
        let mut deform = global.to_vec();
        deform.push("deform");
        deform.extend(&common);
        deform.extend(["--frame", &frame]);
        let expected = obj_vertices(&deformed(dir.path(), &deform, &format!("frame{k}")));
        let (difference, held) = largest_difference(&glb, &expected, k);
        assert!(
            difference <= TOLERANCE,
            "{deformer}, frame {k}: the glb is {difference:e} of the face's size from `xface deform` (at most {TOLERANCE:e})\n{printed}"
        );
        assert!(
            held * 100 >= expected.len() * 95,
            "{deformer}: the glb holds {held} of {} face vertices",
            expected.len()
        );
    }
    printed
}

#[test]
fn the_built_in_head_plays_joy_exactly_under_every_deformer() {
    let _alone = exclusive();
    let Some(joy) = shared_file("data/xface/faps/joy.fap") else {
        return;
    };
    for deformer in ["raised-cosine", "rbf", "ffd"] {
        let printed = check_exact(None, &joy, deformer, &[35, 80]);
        assert!(
            printed.contains("exact: every frame is the rest mesh plus its weighted morph targets"),
            "{printed}"
        );
    }
}

#[test]
fn the_makehuman_head_plays_joy_exactly_under_every_deformer() {
    let _alone = exclusive();
    let (Some(joy), Some(face)) = (shared_file("data/xface/faps/joy.fap"), makehuman_config())
    else {
        return;
    };
    for deformer in ["raised-cosine", "rbf", "ffd"] {
        let printed = check_exact(Some(&face), &joy, deformer, &[35, 80]);
        assert!(printed.contains("exact:"), "{printed}");
    }
}

/// A deformer that is not linear: each zone vertex moves by its feature points' displacements,
/// weighted by closeness, times `1 + |d|/10`.
struct Swelling;

impl Deformer for Swelling {
    fn info(&self) -> PluginInfo {
        PluginInfo::new("swelling", "0.1.0", "nonlinear in the displacements")
    }

    fn bind(
        &self,
        region: &Region,
        _: Option<&str>,
    ) -> Result<Box<dyn BoundDeformer>, DeformerError> {
        let mut rows = vec![Vec::new(); region.vertices.len()];
        for (i, influence) in region.influences.iter().enumerate() {
            let point = &region.points[influence.point as usize];
            for &v in &point.zone {
                let distance =
                    (Vec3::from(region.vertices[v as usize]) - Vec3::from(point.position)).length();
                rows[v as usize].push((i, 1.0 / (1.0 + distance)));
            }
        }
        Ok(Box::new(Swollen(rows)))
    }
}

struct Swollen(Vec<Vec<(usize, f32)>>);

impl BoundDeformer for Swollen {
    fn apply(&self, displacements: &[[f32; 3]], out: &mut [[f32; 3]]) -> Result<(), DeformerError> {
        for (row, o) in self.0.iter().zip(out.iter_mut()) {
            let d: Vec3 = row
                .iter()
                .map(|&(i, w)| w * Vec3::from(displacements[i]))
                .sum();
            *o = (d * (1.0 + d.length() / 10.0)).to_array();
        }
        Ok(())
    }
}

#[test]
fn a_deformer_without_linear_weights_is_baked_exactly_or_refused() {
    use xface_host::gltf::{Frames, GltfError, GltfOptions, build};
    let mut registry = Registry::with_builtins();
    registry
        .register_deformer(Arc::new(Swelling), Origin::BuiltIn)
        .unwrap();
    let options = LoadOptions {
        deformer: Some(DeformerChoice::new("swelling", None).unwrap()),
        ..LoadOptions::default()
    };
    let face = open_face(None, &registry, &options).unwrap().face;
    let hello = workspace().join("configs/examples/hello.fap");
    let mut sampler = Sampler::of(
        open_fap(hello.to_str().unwrap(), Sampling::Hold).unwrap(),
        None,
        None,
    )
    .unwrap();
    let states = sampler.states().unwrap();
    let frames = Frames {
        states: &states,
        fps: sampler.timing().fps(),
    };

    let refused = build(&face, Some(frames), GltfOptions { bake: false }, &mut ())
        .err()
        .unwrap();
    assert!(matches!(refused, GltfError::NotLinear { .. }), "{refused}");
    let message = refused.to_string();
    assert!(
        message.starts_with("the animation is not a sum of morph targets: regions ")
            && message.contains("(deformers without linear weights)")
            && message
                .ends_with("export without --no-bake to bake them as per-frame morph targets"),
        "{message}"
    );

    let document = build(&face, Some(frames), GltfOptions::default(), &mut ()).unwrap();
    let baked = document.summary.baked.clone().expect("something baked");
    assert!(
        baked.what.contains("deformers without linear weights"),
        "{baked:?}"
    );
    assert_eq!(
        document.summary.fap_targets, 0,
        "no region has linear weights"
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("swelling.glb");
    document.write(&path, false).unwrap();
    let glb = Document::read(&path);
    let mut pose = face.rest_pose();
    for k in [40, 70] {
        face.deform_state(&states[k], &mut pose);
        let expected = face.world_positions(&pose);
        let (difference, held) = largest_difference(
            &glb,
            &expected.iter().map(|&p| Vec3::from(p)).collect::<Vec<_>>(),
            k,
        );
        assert!(
            difference <= TOLERANCE,
            "frame {k}: {difference:e} of the face's size from the face's own pose"
        );
        assert!(held * 100 >= expected.len() * 95);
    }
    assert!(
        baked.frames >= 2 && baked.frames <= states.len(),
        "{baked:?}"
    );
}

/// The built-in head playing joy, exported into `dir` as `name` under `deformer`.
fn export_joy(dir: &Path, joy: &Path, deformer: &str, name: &str, face: Option<&Path>) -> String {
    let joy = joy.display().to_string();
    let mut args = vec!["export", "--fap", &joy, "--deformer", deformer, "-o", name];
    let face = face.map(|f| f.display().to_string());
    if let Some(face) = &face {
        args.extend(["--face", face]);
    }
    run(&args, dir)
}

/// `node`, with the validator and three.js installed in tests/gltf (`npm ci --prefix
/// tests/gltf`), or `None` with a notice.
fn node_with(package: &str) -> Option<PathBuf> {
    let folder = workspace().join("tests/gltf");
    let installed = folder.join("node_modules").join(package).is_dir();
    let node = Command::new("node")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !(installed && node) {
        skip(&format!(
            "needs Node.js and tests/gltf/node_modules/{package} (npm ci --prefix tests/gltf)"
        ));
        return None;
    }
    Some(folder)
}

#[test]
fn the_khronos_validator_reports_no_errors_on_any_export() {
    let _alone = exclusive();
    let Some(folder) = node_with("gltf-validator") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    run(&["export", "-o", "rest.glb"], dir.path());
    let mut files = vec!["rest.glb"];
    if let Some(joy) = shared_file("data/xface/faps/joy.fap") {
        export_joy(dir.path(), &joy, "raised-cosine", "joy.gltf", None);
        export_joy(dir.path(), &joy, "ffd", "joy-ffd.glb", None);
        files.extend(["joy.gltf", "joy-ffd.glb"]);
        if let Some(face) = makehuman_config() {
            export_joy(dir.path(), &joy, "rbf", "makehuman.glb", Some(&face));
            files.push("makehuman.glb");
        }
    }
    let output = Command::new("node")
        .arg(folder.join("validate.mjs"))
        .args(files.iter().map(|f| dir.path().join(f)))
        .output()
        .unwrap();
    let report = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "the validator found errors:\n{report}\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    for line in report.lines() {
        let report: serde_json::Value = serde_json::from_str(line).unwrap();
        assert_eq!(report["errors"], 0, "{line}");
        assert_eq!(report["warnings"], 0, "{line}");
    }
    assert_eq!(report.lines().count(), files.len(), "{report}");
}

/// Blender's vertex order for a glTF mesh: per primitive, the vertices its triangles use,
/// ascending (what its importer does, without merging), as face vertices.
fn blender_order(glb: &Document, mesh: gltf::Mesh<'_>) -> Vec<u32> {
    let mut order = Vec::new();
    for primitive in mesh.primitives() {
        let reader = primitive.reader(glb.data());
        let mut used: Vec<u32> = reader.read_indices().expect("indices").into_u32().collect();
        used.sort_unstable();
        used.dedup();
        let vertices = primitive
            .get(&gltf::Semantic::Extras("XFACE_VERTEX".into()))
            .unwrap();
        let face: Vec<u32> = gltf::accessor::Iter::<f32>::new(vertices, glb.data())
            .unwrap()
            .map(|v| v as u32)
            .collect();
        order.extend(used.iter().map(|&i| face[i as usize]));
    }
    order
}

#[test]
fn blender_imports_the_glb_and_its_evaluated_mesh_matches_ours() {
    let _alone = exclusive();
    let Some(joy) = shared_file("data/xface/faps/joy.fap") else {
        return;
    };
    if Command::new("blender").arg("--version").output().is_err() {
        skip("Blender is not installed (Debian: apt-get install blender)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let printed = export_joy(dir.path(), &joy, "raised-cosine", "joy.glb", None);
    assert!(printed.contains("at 25 fps"), "{printed}");
    let frames = [35, 80];
    let json = dir.path().join("blender.json");
    let script = workspace().join("tests/gltf/blender_evaluate.py");
    let output = Command::new("blender")
        .args([
            "-b",
            "--factory-startup",
            "--python-exit-code",
            "1",
            "--python",
        ])
        .arg(&script)
        .arg("--")
        .arg(dir.path().join("joy.glb"))
        .arg("25")
        .arg(&json)
        .args(frames.map(|k| k.to_string()))
        .output()
        .unwrap();
    assert!(
        output.status.success() && json.exists(),
        "Blender failed:\n{}\n{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    let evaluated: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let glb = Document::read(&dir.path().join("joy.glb"));
    for k in frames {
        let frame = k.to_string();
        let deform = [
            "deform",
            "--fap",
            &joy.display().to_string(),
            "--frame",
            &frame,
        ]
        .map(String::from);
        let deform: Vec<&str> = deform.iter().map(String::as_str).collect();
        let expected = obj_vertices(&deformed(dir.path(), &deform, &format!("frame{k}")));
        let size = size(&expected);
        let mut compared = 0;
        for node in glb.document.nodes() {
            let (Some(mesh), Some(name)) = (node.mesh(), node.name()) else {
                continue;
            };
            let points = evaluated["frames"][&frame][name]
                .as_array()
                .unwrap_or_else(|| {
                    panic!("Blender has no object `{name}`: {}", evaluated["objects"])
                });
            let order = blender_order(&glb, mesh);
            assert_eq!(points.len(), order.len(), "{name}: Blender's vertices");
            let mut largest = (0.0f32, 0u32);
            for (point, &v) in points.iter().zip(&order) {
                let p: Vec<f32> = point
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|c| c.as_f64().unwrap() as f32)
                    .collect();
                let difference =
                    (Vec3::new(p[0], p[1], p[2]) - expected[v as usize]).length() / size;
                if difference > largest.0 {
                    largest = (difference, v);
                }
                compared += 1;
            }
            let (difference, v) = largest;
            assert!(
                difference <= TOLERANCE,
                "frame {k}, {name}: Blender puts face vertex {v} {difference:e} of the face's size from `xface deform` (at most {TOLERANCE:e})"
            );
        }
        assert!(
            compared * 100 >= expected.len() * 95,
            "compared {compared} of {}",
            expected.len()
        );
    }
}

/// Headless Chromium with WebGL on the CPU (SwiftShader), at a fixed window size.
fn chromium(args: &[&str], page: &str) -> std::process::Output {
    Command::new("chromium")
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--window-size=1200,1000",
            "--virtual-time-budget=30000",
        ])
        .args(args)
        .arg(page)
        .output()
        .unwrap()
}

/// `name="value"` of the element with `id` in a dumped DOM.
fn attribute<'a>(dom: &'a str, id: &str, name: &str) -> Option<&'a str> {
    let element = &dom[dom.find(&format!("id=\"{id}\""))?..];
    let element = &element[..element.find('>')?];
    let value = &element[element.find(&format!("{name}=\""))? + name.len() + 2..];
    Some(&value[..value.find('"')?])
}

#[test]
fn the_compare_report_shows_every_deformer_in_3d_in_a_real_browser() {
    let _alone = exclusive();
    if Command::new("chromium").arg("--version").output().is_err() {
        skip("Chromium is not installed (Debian: apt-get install chromium)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let hello = workspace().join("configs/examples/hello.fap");
    let hello = hello.display().to_string();
    let args = [
        "compare",
        "--deformer",
        "raised-cosine",
        "--deformer",
        "rbf",
        "--fap",
        &hello,
        "-o",
        "report",
    ];
    let printed = run(&args, dir.path());
    assert!(printed.contains("viewer/ (3D, glb)"), "{printed}");
    for file in ["viewer.js", "models.js", "0.glb", "1.glb"] {
        assert!(
            dir.path().join("report/viewer").join(file).is_file(),
            "{file}"
        );
    }
    // Frame 40 of hello.fap: the jaw open.
    let page = format!("file://{}/report/index.html#t=1.6", dir.path().display());
    let dom = chromium(&["--dump-dom"], &page);
    let dom = String::from_utf8_lossy(&dom.stdout);
    assert_eq!(
        attribute(&dom, "xface-viewer-status", "data-loaded"),
        Some("2"),
        "the viewer did not load both models: {:?}",
        attribute(&dom, "xface-viewer-status", "data-error")
    );
    let panels: Vec<Vec<u32>> = attribute(&dom, "xface-viewer-status", "data-panels")
        .unwrap()
        .split(';')
        .map(|p| p.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let shot = dir.path().join("shot.png");
    let screenshot = format!("--screenshot={}", shot.display());
    let output = chromium(&[&screenshot], &page);
    assert!(
        shot.is_file(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let image = image::open(&shot).unwrap().to_rgb8();
    let background = image::Rgb([0x26, 0x28, 0x2e]);
    for (i, panel) in panels.iter().enumerate() {
        let [x, y, w, h] = panel[..] else {
            panic!("{panel:?}")
        };
        assert!(
            x + w <= image.width() && y + h <= image.height(),
            "panel {i} {panel:?} is off the screenshot"
        );
        let (mut face, mut empty) = (0u32, 0u32);
        for py in y..y + h {
            for px in x..x + w {
                let p = image.get_pixel(px, py);
                let near =
                    p.0.iter()
                        .zip(background.0)
                        .all(|(a, b)| a.abs_diff(b) <= 3);
                if near { empty += 1 } else { face += 1 }
            }
        }
        let area = w * h;
        // The face fills a fair part of its panel, on the panel's background.
        assert!(
            face * 100 >= area * 15,
            "panel {i}: the face covers {face} of {area} pixels"
        );
        assert!(
            empty * 100 >= area * 30,
            "panel {i}: only {empty} of {area} pixels are background"
        );
    }
}
