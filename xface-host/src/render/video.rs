//! A playback written out, headless: one PNG, PNG frames (and the WAV beside them), a GIF, or a
//! video through ffmpeg with the audio muxed in.
//!
//! **API boundary:** [`write()`] takes a [`Playback`], a [`View`] and where to write; progress
//! and notices go to a [`Progress`] the caller gives (a progress bar, a log, nothing).
//! **Invariant:** no existing file is replaced unless asked; without ffmpeg a video becomes
//! PNG frames and the WAV, said through [`Progress::notice`].

use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use xface_plugin_api::{FaceState, SourceError};

use super::gpu::DrawTimes;
use super::{Offscreen, PixelRect, RenderError, View};
pub use crate::animation::sampling::Progress;
use crate::animation::sampling::Recorded;
use crate::files::{WriteError, refuse_existing, write_atomic};
use crate::play::playback::{FrameError, Frames, Playback, check_failures};

/// What a path asks to be written, by its extension.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum VideoOutput {
    /// `.png`: one frame.
    Png(PathBuf),
    /// No known extension: a folder of PNG frames (and the WAV).
    Frames(PathBuf),
    /// `.mp4`, `.mov`, `.mkv`, `.avi`: a video through ffmpeg, with the audio.
    Video(PathBuf),
    /// `.gif`: a quick look, without audio.
    Gif(PathBuf),
}

impl VideoOutput {
    /// What `path` asks for.
    pub fn of(path: &Path) -> VideoOutput {
        let extension = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match extension.as_deref() {
            Some("png") => VideoOutput::Png(path.to_owned()),
            Some("mp4" | "mov" | "mkv" | "avi") => VideoOutput::Video(path.to_owned()),
            Some("gif") => VideoOutput::Gif(path.to_owned()),
            _ => VideoOutput::Frames(path.to_owned()),
        }
    }

    /// The file written, unless this is a folder of frames.
    pub fn file(&self) -> Option<&Path> {
        match self {
            VideoOutput::Png(path) | VideoOutput::Gif(path) | VideoOutput::Video(path) => {
                Some(path)
            }
            VideoOutput::Frames(_) => None,
        }
    }
}

/// Choices of a write beyond the view.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VideoOptions {
    /// Replace files that exist (by default nothing is replaced).
    pub force: bool,
    /// The time of a [`VideoOutput::Png`] frame, in seconds.
    pub time: f64,
    /// A video to show on the left of the face, in step with it and at its height, its audio
    /// the output's (a tracked performance beside the face playing it); a video output only.
    pub beside: Option<PathBuf>,
}

/// Why a playback could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum VideoError {
    /// The renderer failed.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// The animation could not be sampled.
    #[error(transparent)]
    Source(#[from] SourceError),
    /// A frame could not be played (a deformer failed on it: drawn, the region would sit at
    /// rest without a word).
    #[error(transparent)]
    Frame(#[from] FrameError),
    /// A file exists, or could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// A file or folder could not be written.
    #[error("cannot write {}: {reason}", .path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// ffmpeg could not run or failed.
    #[error("ffmpeg failed: {0}")]
    Ffmpeg(String),
    /// A video's frame size the encoder's colour format (4:2:0) cannot take: odd, or zero.
    #[error(
        "a video's width and height must be even and at least 2 (H.264 in 4:2:0 colour), found {width}x{height}"
    )]
    OddSize {
        /// Width asked for.
        width: u32,
        /// Height asked for.
        height: u32,
    },
    /// A frame handed to a video encoder is not of the video's size.
    #[error("a video frame must be {width}x{height} RGBA8 ({} bytes), found {found} bytes", *width as usize * *height as usize * 4)]
    FrameSize {
        /// The video's width.
        width: u32,
        /// Its height.
        height: u32,
        /// Bytes handed over.
        found: usize,
    },
    /// A video was asked for and ffmpeg is not installed.
    #[error("ffmpeg is not installed (sudo apt-get install ffmpeg)")]
    NoFfmpeg,
    /// A video beside the face was asked for an output that is not a video.
    #[error(
        "a video beside the face needs a video output (.mp4, .mov, .mkv, .avi), not {}",
        .0.display()
    )]
    BesideNeedsVideo(PathBuf),
}

/// What was written.
#[derive(Clone, Debug, PartialEq)]
pub struct Written {
    /// Where, and what.
    pub output: WrittenKind,
    /// Frames written.
    pub frames: u32,
    /// Their rate.
    pub fps: f64,
    /// Their size in pixels.
    pub size: (u32, u32),
    /// The graphics adapter that drew them.
    pub adapter: String,
    /// The soundtrack written or muxed in.
    pub audio: Option<PathBuf>,
    /// Where the time went.
    pub timings: RenderTimings,
}

/// Where the time of a render went, summed over its frames.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RenderTimings {
    /// Finding the part of the frame the animation covers: the animation sampled (once, kept),
    /// each frame posed an extra time and projected (`animation_bounds`).
    pub bounds: Duration,
    /// Making each frame's pose: the animation, the deformers, the normals.
    pub pose: Duration,
    /// Drawing and reading back ([`Offscreen::times`]).
    pub draw: DrawTimes,
    /// Handing the pixels to the encoder: PNG or GIF encoding here, or writing into ffmpeg's
    /// pipe (which waits while ffmpeg is behind).
    pub encode: Duration,
    /// Waiting for the encoder after the last frame (ffmpeg finishing the file).
    pub finish: Duration,
}

impl RenderTimings {
    /// Each stage, named, in the order a frame goes through them.
    pub fn stages(&self) -> [(&'static str, Duration); 7] {
        [
            ("bounds (sampling, what frames cover)", self.bounds),
            ("pose (animation, deformers, normals)", self.pose),
            ("upload and commands", self.draw.upload),
            ("GPU: draw, MSAA resolve, copy", self.draw.gpu),
            ("read-back copy", self.draw.read_back),
            ("encoder (taking the frame)", self.encode),
            ("encoder (finishing the file)", self.finish),
        ]
    }
}

/// Where a write went.
#[derive(Clone, Debug, PartialEq)]
pub enum WrittenKind {
    /// One PNG, of the frame at this time.
    Png(PathBuf, f64),
    /// PNG frames in a folder.
    Frames(PathBuf),
    /// PNG frames in a folder, for want of ffmpeg, instead of a video.
    FramesInstead(PathBuf),
    /// A GIF.
    Gif(PathBuf),
    /// A video.
    Video(PathBuf),
}

impl fmt::Display for Written {
    /// One line saying what was written, e.g. `wrote joy.mp4 (108 frames at 25 fps, …)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (width, height) = self.size;
        let (frames, fps, adapter) = (self.frames, self.fps, &self.adapter);
        match &self.output {
            WrittenKind::Png(path, time) => write!(
                f,
                "wrote {} ({width}x{height}, {time:.3} s, {adapter})",
                path.display()
            ),
            WrittenKind::Frames(folder) => write!(
                f,
                "wrote {frames} frames into {} ({width}x{height}, {fps} fps, {adapter})",
                folder.display()
            ),
            WrittenKind::FramesInstead(folder) => {
                write!(f, "wrote {frames} frames into {}", folder.display())
            }
            WrittenKind::Gif(path) => {
                write!(f, "wrote {} ({frames} frames, {adapter})", path.display())
            }
            WrittenKind::Video(path) => {
                write!(
                    f,
                    "wrote {} ({frames} frames at {fps} fps, {width}x{height}",
                    path.display()
                )?;
                if let Some(wav) = &self.audio {
                    write!(f, ", audio {}", wav.display())?;
                }
                write!(f, ", {adapter})")
            }
        }
    }
}

/// Renders `playback` as `output` asks, drawn as `view` says.
pub fn write(
    playback: &mut Playback,
    view: View,
    output: &VideoOutput,
    options: VideoOptions,
    progress: &mut dyn Progress,
) -> Result<Written, VideoError> {
    if let Some(path) = output.file() {
        refuse_existing(path, options.force)?;
    }
    let timing = playback.timing();
    // ffmpeg starts first: it loads its libraries while the renderer is made.
    let encoder = match (output, &options.beside) {
        (VideoOutput::Video(path), Some(beside)) => {
            let size = (view.width, view.height);
            Some(VideoEncoder::start_beside(
                path,
                size,
                timing.fps(),
                beside,
            )?)
        }
        (VideoOutput::Video(path), None) => {
            let size = (view.width, view.height);
            match VideoEncoder::start(path, size, timing.fps(), playback.audio()) {
                Ok(encoder) => Some(encoder),
                Err(VideoError::NoFfmpeg) => None,
                Err(e) => return Err(e),
            }
        }
        (other, Some(_)) => {
            let path = other.file().map_or_else(
                || match other {
                    VideoOutput::Frames(folder) => folder.clone(),
                    _ => PathBuf::new(),
                },
                Path::to_owned,
            );
            return Err(VideoError::BesideNeedsVideo(path));
        }
        _ => None,
    };
    let mut offscreen = Offscreen::new(playback.face(), view)?;
    let mut written = Written {
        output: WrittenKind::Frames(PathBuf::new()),
        frames: timing.frame_count(),
        fps: timing.fps(),
        size: offscreen.size(),
        adapter: offscreen.gpu.adapter_name(),
        audio: playback.audio().map(Path::to_owned),
        timings: RenderTimings::default(),
    };
    written.output = match output {
        VideoOutput::Png(path) => {
            let size = offscreen.size();
            let pose = playback.pose_at(options.time)?;
            check_failures(pose, timing.frame_at(options.time))?;
            let pixels = offscreen.render(pose)?;
            save_png(path, size, pixels)?;
            written.frames = 1;
            WrittenKind::Png(path.clone(), options.time)
        }
        VideoOutput::Frames(folder) => {
            written.timings =
                write_frames(playback, &mut offscreen, folder, options.force, progress)?;
            WrittenKind::Frames(folder.clone())
        }
        VideoOutput::Gif(path) => {
            written.timings = write_gif(playback, &mut offscreen, path, progress)?;
            written.audio = None;
            WrittenKind::Gif(path.clone())
        }
        VideoOutput::Video(path) => match encoder {
            Some(encoder) => {
                written.timings = write_video(playback, &mut offscreen, encoder, progress)?;
                WrittenKind::Video(path.clone())
            }
            None => {
                let folder = path.with_extension("frames");
                progress.notice(&format!(
                    "ffmpeg is not installed (sudo apt-get install ffmpeg): writing the PNG frames and the WAV into {} instead",
                    folder.display()
                ));
                written.timings =
                    write_frames(playback, &mut offscreen, &folder, options.force, progress)?;
                WrittenKind::FramesInstead(folder)
            }
        },
    };
    written.timings.draw = offscreen.times();
    Ok(written)
}

/// Writes RGBA8 rows as a PNG.
pub(crate) fn save_png(
    path: &Path,
    (width, height): (u32, u32),
    pixels: &[u8],
) -> Result<(), VideoError> {
    use image::ImageEncoder;
    // Encoded in memory, then written through the one checked path (every write and the sync
    // checked, renamed into place): a full disk is an error, never a 0-byte PNG.
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(pixels, width, height, image::ExtendedColorType::Rgba8)
        .map_err(|e| VideoError::Io {
            path: path.to_owned(),
            reason: e.to_string(),
        })?;
    write_atomic(path, &png, true)?;
    Ok(())
}

/// The name of frame `index` in a folder of frames.
pub(crate) fn frame_file(index: u32) -> String {
    format!("frame_{index:05}.png")
}

/// Copies the soundtrack into `folder` (beside frames), unless it is there already.
pub(crate) fn copy_audio(wav: &Path, folder: &Path, force: bool) -> Result<(), VideoError> {
    let copy = folder.join(wav.file_name().unwrap_or("audio.wav".as_ref()));
    if copy == wav {
        return Ok(());
    }
    refuse_existing(&copy, force)?;
    std::fs::copy(wav, &copy).map_err(|e| VideoError::Io {
        path: copy.clone(),
        reason: format!("cannot copy {}: {e}", wav.display()),
    })?;
    Ok(())
}

fn write_frames(
    playback: &mut Playback,
    offscreen: &mut Offscreen,
    folder: &Path,
    force: bool,
    progress: &mut dyn Progress,
) -> Result<RenderTimings, VideoError> {
    std::fs::create_dir_all(folder).map_err(|e| VideoError::Io {
        path: folder.to_owned(),
        reason: e.to_string(),
    })?;
    let size = offscreen.size();
    let timings = each_frame(playback, offscreen, progress, |index, pixels| {
        let path = folder.join(frame_file(index));
        refuse_existing(&path, force)?;
        save_png(&path, size, pixels).map(|()| true)
    })?;
    if let Some(wav) = playback.audio() {
        copy_audio(wav, folder, force)?;
    }
    Ok(timings)
}

/// The longest animation (in frames) whose states a render of frames keeps ([`write()`]), to
/// draw only the part of the frame they cover: a state is a few hundred bytes (more with many
/// morph weights), so some megabytes; a longer one is drawn whole, sampled as it plays.
pub(crate) const MOST_FRAMES_KEPT: u32 = 15_000;

/// The part of `offscreen`'s frame that `playback`'s face covers in any of `states` (each posed,
/// [`Offscreen::pixel_bounds`]); `None` when that is not bounded.
pub(crate) fn animation_bounds(
    playback: &mut Playback,
    offscreen: &Offscreen,
    states: &[FaceState],
) -> Option<PixelRect> {
    states
        .iter()
        .map(|state| offscreen.pixel_bounds(playback.pose_of(state)))
        .reduce(|a, b| Some(a?.union(b?)))
        .flatten()
}

/// Draws every frame of `playback` and hands its pixels to `encode` (which says whether to go
/// on), timing the pose, the drawing and the encoding. The animation is sampled once, in order
/// (a stream cannot go back), and only the part of the frame it covers is drawn
/// (`animation_bounds`, [`Offscreen::draw_only`]), so each frame is the same whatever was
/// drawn before it; past [`MOST_FRAMES_KEPT`] frames it is sampled as it plays and drawn whole.
/// Each frame is drawn while the one before it is encoded ([`Offscreen::render_ahead`]).
fn each_frame(
    playback: &mut Playback,
    offscreen: &mut Offscreen,
    progress: &mut dyn Progress,
    encode: impl FnMut(u32, &[u8]) -> Result<bool, VideoError>,
) -> Result<RenderTimings, VideoError> {
    let timing = playback.timing();
    let mut timings = RenderTimings::default();
    let started = Instant::now();
    let kept = if timing.frame_count() <= MOST_FRAMES_KEPT {
        let states = playback.sampler_mut().states()?;
        offscreen.draw_only(animation_bounds(playback, offscreen, &states))?;
        Some(states)
    } else {
        offscreen.draw_only(None)?;
        None
    };
    timings.bounds = started.elapsed();
    // Frames sampled for the bounds play again from those states (a stream cannot go back).
    let sampled = kept.map(|states| Recorded::new(states, timing).into_sampler());
    let original = sampled.map(|s| std::mem::replace(playback.sampler_mut(), s));
    let drawn = draw_each(playback, offscreen, progress, &mut timings, encode);
    if let Some(original) = original {
        playback.set_sampler(original);
    }
    drawn?;
    progress.finish();
    Ok(timings)
}

/// Draws every frame of `playback` and encodes it: each step draws the next frame (none after
/// the last) and encodes the one before it.
fn draw_each(
    playback: &mut Playback,
    offscreen: &mut Offscreen,
    progress: &mut dyn Progress,
    timings: &mut RenderTimings,
    mut encode: impl FnMut(u32, &[u8]) -> Result<bool, VideoError>,
) -> Result<(), VideoError> {
    let mut frames = Frames::all(playback.timing());
    progress.start(frames.remaining());
    let mut previous = None;
    loop {
        let started = Instant::now();
        let next = frames.next(playback).transpose()?;
        let index = next.map(|frame| frame.index);
        timings.pose += started.elapsed();
        let pixels = offscreen.render_ahead(next.map(|frame| frame.pose))?;
        if let (Some(index), Some(pixels)) = (previous, pixels) {
            let started = Instant::now();
            let go_on = encode(index, pixels)?;
            timings.encode += started.elapsed();
            if !go_on {
                break;
            }
            progress.tick();
        }
        if index.is_none() {
            break;
        }
        previous = index;
    }
    Ok(())
}

fn write_gif(
    playback: &mut Playback,
    offscreen: &mut Offscreen,
    path: &Path,
    progress: &mut dyn Progress,
) -> Result<RenderTimings, VideoError> {
    let encoding = |e: image::ImageError| VideoError::Io {
        path: path.to_owned(),
        reason: e.to_string(),
    };
    // Encoded in memory and written whole at the end: a failure leaves no half GIF, and the
    // trailer the encoder writes when dropped cannot fail unseen.
    let mut bytes = Vec::new();
    let mut encoder = image::codecs::gif::GifEncoder::new_with_speed(&mut bytes, 20);
    encoder
        .set_repeat(image::codecs::gif::Repeat::Infinite)
        .map_err(encoding)?;
    let (width, height) = offscreen.size();
    let fps = playback.timing().fps();
    let delay = image::Delay::from_numer_denom_ms((1000.0 / fps * 1000.0) as u32, 1000);
    let timings = each_frame(playback, offscreen, progress, |_, pixels| {
        let buffer =
            image::RgbaImage::from_raw(width, height, pixels.to_vec()).ok_or_else(|| {
                VideoError::Io {
                    path: path.to_owned(),
                    reason: "frame size mismatch".to_owned(),
                }
            })?;
        encoder
            .encode_frame(image::Frame::from_parts(buffer, 0, 0, delay))
            .map_err(encoding)?;
        Ok(true)
    })?;
    drop(encoder);
    write_atomic(path, &bytes, true)?;
    Ok(timings)
}

fn write_video(
    playback: &mut Playback,
    offscreen: &mut Offscreen,
    mut encoder: VideoEncoder,
    progress: &mut dyn Progress,
) -> Result<RenderTimings, VideoError> {
    let mut timings = each_frame(playback, offscreen, progress, |_, pixels| {
        encoder.frame(pixels)
    })?;
    let finishing = Instant::now();
    encoder.finish()?;
    timings.finish = finishing.elapsed();
    Ok(timings)
}

/// A video being written by ffmpeg: RGBA frames in, H.264 (with the soundtrack muxed in as
/// AAC) out. Dropped before [`VideoEncoder::finish`] (an error on the way), it stops ffmpeg and
/// removes the unfinished file.
pub struct VideoEncoder {
    child: Option<std::process::Child>,
    stdin: Option<std::process::ChildStdin>,
    path: PathBuf,
    /// The frame being piped, in the encoder's colour format.
    planes: yuv::YuvPlanarImageMut<'static, u8>,
}

impl VideoEncoder {
    /// Starts ffmpeg writing `path` from frames of `size` pixels (each even, as the encoder's
    /// colour format needs: [`VideoError::OddSize`]) at `fps`; [`VideoError::NoFfmpeg`] when it
    /// is not installed.
    pub fn start(
        path: &Path,
        size: (u32, u32),
        fps: f64,
        audio: Option<&Path>,
    ) -> Result<VideoEncoder, VideoError> {
        let mut command = Self::command(size, fps)?;
        if let Some(wav) = audio {
            command
                .arg("-i")
                .arg(wav)
                .args(["-c:a", "aac", "-b:a", "128k"]);
        }
        Self::spawn(command, path, size)
    }

    /// Starts ffmpeg as [`VideoEncoder::start`] does, with the video `beside` on the left of
    /// the frames: its frames taken at `fps` from its start (in step with the face's), scaled
    /// to their height, and its audio as the output's.
    fn start_beside(
        path: &Path,
        size: (u32, u32),
        fps: f64,
        beside: &Path,
    ) -> Result<VideoEncoder, VideoError> {
        let mut command = Self::command(size, fps)?;
        let height = size.1;
        command
            .arg("-i")
            .arg(beside)
            .arg("-filter_complex")
            .arg(format!(
                "[1:v]fps={fps},scale=-2:{height},setsar=1,format=yuv420p[beside];[beside][0:v]hstack=inputs=2[both]"
            ))
            .args(["-map", "[both]", "-map", "1:a?", "-c:a", "aac", "-b:a", "128k"])
            .arg("-shortest");
        Self::spawn(command, path, size)
    }

    /// ffmpeg reading `size` frames at `fps` from its standard input.
    fn command((width, height): (u32, u32), fps: f64) -> Result<Command, VideoError> {
        if width < 2 || height < 2 || width % 2 != 0 || height % 2 != 0 {
            return Err(VideoError::OddSize { width, height });
        }
        let mut command = Command::new("ffmpeg");
        command
            .args(["-hide_banner", "-loglevel", "error", "-y"])
            .args(["-f", "rawvideo", "-pix_fmt", "yuv420p"])
            .args(["-s", &format!("{width}x{height}")])
            .args(["-r", &fps.to_string()])
            .args(["-i", "-"]);
        Ok(command)
    }

    fn spawn(
        mut command: Command,
        path: &Path,
        (width, height): (u32, u32),
    ) -> Result<VideoEncoder, VideoError> {
        command
            .args(["-c:v", "libx264"])
            // The renderer needs both cores of a small machine: x264's fastest preset takes
            // least from it (at CRF 20, joy.fap's video is 41.6 dB PSNR against its frames in
            // RGB, in a file about five times as large as veryfast's).
            .args(["-preset", "ultrafast", "-crf", "20"])
            .arg(path)
            .stdin(Stdio::piped())
            .stderr(Stdio::piped());
        let mut child = command.spawn().map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => VideoError::NoFfmpeg,
            _ => VideoError::Ffmpeg(format!("cannot run it: {e}")),
        })?;
        let stdin = child.stdin.take();
        Ok(VideoEncoder {
            child: Some(child),
            stdin,
            path: path.to_owned(),
            planes: yuv::YuvPlanarImageMut::alloc(width, height, yuv::YuvChromaSubsampling::Yuv420),
        })
    }

    /// Hands ffmpeg one frame of RGBA8 rows (sRGB, top to bottom, of the size it was started
    /// with: [`VideoError::FrameSize`] otherwise); `false` once ffmpeg has stopped reading (its
    /// own message follows from [`VideoEncoder::finish`]).
    ///
    /// The frame is converted to YUV 4:2:0 here (BT.601, limited range: what ffmpeg's own
    /// conversion of RGBA gave), by SIMD code several times faster than ffmpeg's, so that the
    /// pipe carries 2.7 times fewer bytes and ffmpeg takes less of a small machine's CPU from
    /// the renderer.
    pub fn frame(&mut self, pixels: &[u8]) -> Result<bool, VideoError> {
        let planes = &mut self.planes;
        let (width, height) = (planes.width, planes.height);
        let wrong_size = || VideoError::FrameSize {
            width,
            height,
            found: pixels.len(),
        };
        if pixels.len() != width as usize * height as usize * 4 {
            return Err(wrong_size());
        }
        yuv::rgba_to_yuv420(
            planes,
            pixels,
            width * 4,
            yuv::YuvRange::Limited,
            yuv::YuvStandardMatrix::Bt601,
            yuv::YuvConversionMode::Balanced,
        )
        // With the size checked here and at the start, what is left to refuse is the size.
        .map_err(|_| wrong_size())?;
        let Some(stdin) = self.stdin.as_mut() else {
            return Ok(false);
        };
        Ok([&planes.y_plane, &planes.u_plane, &planes.v_plane]
            .into_iter()
            .all(|plane| stdin.write_all(plane.borrow()).is_ok()))
    }

    /// Closes the input and waits for ffmpeg to finish the file.
    pub fn finish(mut self) -> Result<(), VideoError> {
        drop(self.stdin.take());
        let Some(child) = self.child.take() else {
            return Ok(());
        };
        let output = child
            .wait_with_output()
            .map_err(|e| VideoError::Ffmpeg(format!("it did not finish: {e}")))?;
        let stderr = String::from_utf8_lossy(&output.stderr);
        if !output.status.success() {
            let _ = std::fs::remove_file(&self.path);
            return Err(VideoError::Ffmpeg(format!(
                "{}: {}",
                output.status,
                stderr.trim()
            )));
        }
        // ffmpeg exits 0 when it cannot write the end of the file (a full disk), leaving a
        // truncated video; it says so on its standard error.
        let unwritten: Vec<&str> = stderr
            .lines()
            .filter_map(|line| {
                line.find("Error writing")
                    .or_else(|| line.find("Error closing file"))
                    .map(|at| &line[at..])
            })
            .collect();
        if !unwritten.is_empty() {
            let _ = std::fs::remove_file(&self.path);
            return Err(VideoError::Ffmpeg(unwritten.join("; ")));
        }
        Ok(())
    }
}

impl Drop for VideoEncoder {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            drop(self.stdin.take());
            let _ = child.kill();
            let _ = child.wait();
            let _ = std::fs::remove_file(&self.path);
        }
    }
}
