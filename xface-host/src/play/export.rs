//! A face's pose as OBJ, in the vertex order of the files it was read from (diff it in Blender
//! or MeshLab): one file per mesh, every `v` line replaced, everything else kept.

use std::path::{Path, PathBuf};

use xface_plugin_api::{SourceError, Vec3};

use super::playback::{FrameError, Frames, Playback};
use crate::animation::sampling::Progress;
use crate::face::{Face, Pose};
use crate::files::{WriteError, write_atomic};
use crate::mesh::with_positions;

/// Why a pose could not be written as OBJ.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExportError {
    /// A mesh's file could not be read again.
    #[error("cannot read mesh {mesh} of the face: {reason}")]
    Read {
        /// The mesh, in config order.
        mesh: usize,
        /// Why.
        reason: String,
    },
    /// A file exists or could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// The folder could not be created.
    #[error("cannot create {}: {reason}", .path.display())]
    Folder {
        /// The folder.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The animation could not be sampled.
    #[error(transparent)]
    Source(#[from] SourceError),
    /// A frame could not be played.
    #[error(transparent)]
    Frame(#[from] FrameError),
}

/// Writes poses of one face as OBJ files.
pub struct ObjExport {
    /// Each mesh's OBJ text at rest.
    originals: Vec<String>,
}

impl ObjExport {
    /// Reads the face's meshes (a built-in mesh is written out).
    pub fn new(face: &Face) -> Result<ObjExport, ExportError> {
        let originals = (0..face.meshes.len())
            .map(|mesh| {
                face.rest_obj(mesh).map_err(|e| ExportError::Read {
                    mesh,
                    reason: e.to_string(),
                })
            })
            .collect::<Result<_, _>>()?;
        Ok(ObjExport { originals })
    }

    /// The files a pose is written to at `output`: `output` itself for a face of one mesh,
    /// else `NAME.<mesh>.obj` each.
    pub(crate) fn files(&self, face: &Face, output: &Path) -> Vec<PathBuf> {
        if self.originals.len() == 1 {
            return vec![output.to_owned()];
        }
        (0..self.originals.len())
            .map(|m| {
                let mesh = face.mesh_files[m]
                    .as_ref()
                    .and_then(|p| p.file_stem())
                    .map_or(format!("{m}"), |s| s.to_string_lossy().into_owned());
                output.with_extension(format!("{mesh}.obj"))
            })
            .collect()
    }

    /// Writes `pose` (in the world: the head's turn baked in); returns the files written.
    pub fn write(
        &self,
        face: &Face,
        pose: &Pose,
        output: &Path,
        force: bool,
    ) -> Result<Vec<PathBuf>, ExportError> {
        let world = face.world_positions(pose);
        let files = self.files(face, output);
        for (m, (original, path)) in self.originals.iter().zip(&files).enumerate() {
            let text = with_positions(original, &world[face.mesh_range(m)]);
            write_atomic(path, text.as_bytes(), force)?;
        }
        Ok(files)
    }
}

/// Every frame of `playback` as OBJ files `STEM_NNNNN.obj` in `folder`; returns the frames.
pub fn write_obj_frames(
    playback: &mut Playback,
    folder: &Path,
    stem: &str,
    force: bool,
    progress: &mut dyn Progress,
) -> Result<u32, ExportError> {
    std::fs::create_dir_all(folder).map_err(|e| ExportError::Folder {
        path: folder.to_owned(),
        reason: e.to_string(),
    })?;
    let export = ObjExport::new(playback.face())?;
    let timing = playback.timing();
    let mut frames = Frames::all(timing);
    progress.start(frames.remaining());
    while let Some(frame) = frames.next(playback) {
        let index = frame?.index;
        let path = folder.join(format!("{stem}_{index:05}.obj"));
        export.write(playback.face(), playback.pose(), &path, force)?;
        progress.tick();
    }
    progress.finish();
    Ok(timing.frame_count())
}

/// The largest distance any vertex moved from rest, and which face vertex.
pub fn largest_displacement(face: &Face, pose: &Pose) -> (f32, usize) {
    let rest = face.meshes.iter().flat_map(|m| m.positions.iter());
    let distance = |a: &Vec3, b: &Vec3| {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    rest.zip(&face.world_positions(pose))
        .map(|(a, b)| distance(a, b))
        .enumerate()
        .fold(
            (0.0, 0),
            |best, (v, d)| if d > best.0 { (d, v) } else { best },
        )
}
