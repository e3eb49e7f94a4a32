//! The report's 3D viewer: each contender's face and animation as glb, played side by side in
//! the browser by three.js, bundled into the report so that it opens offline from the file
//! system (no CDN, no server).
//!
//! Browsers refuse module scripts and `fetch` on `file://` pages, so the viewer is one classic
//! script (three.js, its glTF loader and orbit controls, and `assets/viewer/viewer.js`,
//! bundled by esbuild: `npm run build-viewer` in `tests/gltf`) and the models come as base64
//! in a second one, `viewer/models.js`. The glb files are written beside it for other tools.

use std::path::Path;

use base64::Engine;
use xface_plugin_api::FaceState;

use super::Result;
use crate::files::write_atomic;
use crate::gltf::{Frames, GltfOptions, build};

/// three.js and the viewer, bundled (MIT, three.js authors; the licence is at the end).
const BUNDLE: &str = include_str!("../../assets/viewer/viewer.bundle.js");

/// Writes `viewer/` into the report folder: `viewer.js`, `models.js` and `N.glb` per
/// contender (in `results`' order); `reference` is the label the heat map measures against.
pub(crate) fn write_viewer(
    folder: &Path,
    results: &[Result],
    states: &[FaceState],
    fps: f64,
    reference: &str,
) -> std::result::Result<(), String> {
    let dir = folder.join("viewer");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut models = Vec::new();
    for (i, result) in results.iter().enumerate() {
        let frames = Frames { states, fps };
        let document = build(&result.face, Some(frames), GltfOptions::default(), &mut ())
            .map_err(|e| format!("{}: {e}", result.contender.label))?;
        let path = dir.join(format!("{i}.glb"));
        document.write(&path, true).map_err(|e| e.to_string())?;
        let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        models.push(serde_json::json!({
            "label": result.contender.label,
            "file": format!("{i}.glb"),
            "glb": base64::engine::general_purpose::STANDARD.encode(bytes),
        }));
    }
    let data = serde_json::json!({
        "fps": fps,
        "frames": states.len(),
        "reference": reference,
        "models": models,
    });
    let script = format!("window.XFACE_VIEWER = {data};\n");
    for (name, contents) in [("models.js", script.as_str()), ("viewer.js", BUNDLE)] {
        let path = dir.join(name);
        write_atomic(&path, contents.as_bytes(), true).map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// The viewer's section of `index.html`.
pub(crate) fn html() -> &'static str {
    concat!(
        "<h2>In 3D</h2>\n",
        "<p>Each deformer's face playing the animation (drag to turn them all, scroll to zoom); ",
        "<em>difference</em> colours each face by its distance from the reference's at this time ",
        "(blue none, yellow the largest). The models are in <code>viewer/N.glb</code>.</p>\n",
        "<style>#xface-viewer{display:flex;gap:8px;flex-wrap:wrap}.xface-panel{margin:0}",
        ".xface-panel figcaption{text-align:center}#xface-viewer-time{width:60%}</style>\n",
        "<p><button id=\"xface-viewer-play\">play</button> ",
        "<input id=\"xface-viewer-time\" type=\"range\" min=\"0\" max=\"0\" value=\"0\"> ",
        "<span id=\"xface-viewer-clock\"></span> ",
        "<label><input id=\"xface-viewer-heat\" type=\"checkbox\"> difference</label> ",
        "<span id=\"xface-viewer-scale\"></span></p>\n",
        "<div id=\"xface-viewer\"></div>\n",
        "<p>Viewer: <span id=\"xface-viewer-status\">loading…</span></p>\n",
        "<script src=\"viewer/models.js\"></script>\n<script src=\"viewer/viewer.js\"></script>\n",
    )
}
