//! A face in a window (winit), drawn by the same renderer as offscreen frames.
//!
//! - `Screen`: a window and what draws a pose into it.
//! - [`play`]: a playback in real time with its audio (`xface play`): space pause/resume,
//!   ←/→ seek 1 s, r rewind, d cycle the deformer of every region (the config's own, then
//!   each registered deformer) on the same animation, q or Esc quit; the title shows time,
//!   frame, frames per second and the deformer.
//! - [`show_stage`]: what a live player publishes to a [`Stage`] (`xface serve --window`).
//!
//! **Invariant:** these run the event loop on the calling thread, which must be the main
//! thread (winit's rule); they return when the window closes.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use winit::application::ApplicationHandler;
use winit::event::{ElementState, KeyEvent, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};
use xface_plugin_api::SourceError;

use super::stage::Stage;
use super::{Camera, FaceRenderer, Gpu, RenderError, config_camera};
use crate::config::{ConfigFile, DeformerChoice};
use crate::face::{Face, FaceLoadError, LoadOptions, Pose, load_face, open_face};
use crate::play::clock::{Clock, Soundtrack};
use crate::play::playback::Playback;
use crate::plugins::Registry;
use crate::render::Targets;

/// Why a window could not show a face.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WindowError {
    /// Neither `DISPLAY` nor `WAYLAND_DISPLAY` is set.
    #[error("no display (neither DISPLAY nor WAYLAND_DISPLAY is set)")]
    NoDisplay,
    /// The display could not be opened, or the event loop failed.
    #[error("cannot open the display ({0})")]
    Display(String),
    /// A window could not be opened or drawn into.
    #[error("{0}")]
    Window(String),
    /// The renderer failed.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// The animation could not be sampled.
    #[error(transparent)]
    Source(#[from] SourceError),
    /// The face to show did not load.
    #[error(transparent)]
    Face(#[from] FaceLoadError),
    /// `exit_after` is not a time.
    #[error("quit after {0} s: expected a number of seconds from 0")]
    ExitAfter(f64),
}

/// Whether a display is there to open windows on.
pub fn has_display() -> bool {
    std::env::var_os("DISPLAY").is_some() || std::env::var_os("WAYLAND_DISPLAY").is_some()
}

fn event_loop() -> Result<EventLoop<()>, WindowError> {
    if !has_display() {
        return Err(WindowError::NoDisplay);
    }
    EventLoop::new().map_err(|e| WindowError::Display(e.to_string()))
}

/// A window and what draws a face into it.
pub(crate) struct Screen {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    view_format: wgpu::TextureFormat,
    gpu: Gpu,
    renderer: FaceRenderer,
    targets: Targets,
}

/// How a window looks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScreenLook {
    /// Inner size in pixels.
    pub size: (u32, u32),
    /// Samples per pixel, 1 or 4.
    pub samples: u32,
    /// The camera; `None` frames the face.
    pub camera: Option<Camera>,
    /// Background colour, sRGB.
    pub background: [f32; 3],
}

impl Screen {
    /// Opens a window drawing `face`.
    pub(crate) fn open(
        event_loop: &ActiveEventLoop,
        face: &Face,
        look: ScreenLook,
    ) -> Result<Screen, WindowError> {
        let (width, height) = look.size;
        let attributes = Window::default_attributes()
            .with_title("xface")
            .with_inner_size(winit::dpi::PhysicalSize::new(width, height));
        let window = Arc::new(
            event_loop
                .create_window(attributes)
                .map_err(|e| WindowError::Window(format!("cannot open a window: {e}")))?,
        );
        let instance = Gpu::instance(wgpu::Backends::all());
        let surface = instance
            .create_surface(window.clone())
            .map_err(|e| WindowError::Window(format!("cannot draw into the window: {e}")))?;
        let gpu = Gpu::new(instance, Some(&surface))?;
        let size = window.inner_size();
        let (width, height) = (size.width.max(1), size.height.max(1));
        let mut config = surface
            .get_default_config(&gpu.adapter, width, height)
            .ok_or_else(|| {
                WindowError::Window("the window cannot be drawn by this adapter".to_owned())
            })?;
        let view_format = config.format.add_srgb_suffix();
        config.view_formats = vec![view_format];
        config.present_mode = wgpu::PresentMode::AutoVsync;
        surface.configure(&gpu.device, &config);
        let aspect = width as f32 / height as f32;
        let renderer = FaceRenderer::new(
            &gpu,
            face,
            view_format,
            look.samples,
            look.camera,
            look.background,
            aspect,
        )?;
        let targets = Targets::new(&gpu.device, width, height, view_format, look.samples);
        Ok(Screen {
            window,
            surface,
            config,
            view_format,
            gpu,
            renderer,
            targets,
        })
    }

    /// Draws a pose; returns whether a frame was shown (not when the surface is being
    /// reconfigured).
    pub(crate) fn draw(&mut self, pose: &Pose) -> bool {
        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(frame)
            | wgpu::CurrentSurfaceTexture::Suboptimal(frame) => frame,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&self.gpu.device, &self.config);
                return false;
            }
            _ => return false,
        };
        let view = frame.texture.create_view(&wgpu::TextureViewDescriptor {
            format: Some(self.view_format),
            ..Default::default()
        });
        let aspect = self.config.width as f32 / self.config.height as f32;
        self.renderer.update(&self.gpu, pose, aspect);
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("window"),
            });
        match &self.targets.msaa {
            Some(msaa) => {
                self.renderer
                    .encode(&mut encoder, msaa, Some(&view), &self.targets.depth, None)
            }
            None => self
                .renderer
                .encode(&mut encoder, &view, None, &self.targets.depth, None),
        }
        self.gpu.queue.submit([encoder.finish()]);
        self.gpu.queue.present(frame);
        true
    }

    /// Shows `title` in the window's title bar.
    pub(crate) fn set_title(&self, title: &str) {
        self.window.set_title(title);
    }

    /// Asks for a redraw event.
    pub(crate) fn request_redraw(&self) {
        self.window.request_redraw();
    }

    /// Follows the window's new size.
    pub(crate) fn resize(&mut self, width: u32, height: u32) {
        self.config.width = width.max(1);
        self.config.height = height.max(1);
        self.surface.configure(&self.gpu.device, &self.config);
        self.targets = Targets::new(
            &self.gpu.device,
            self.config.width,
            self.config.height,
            self.view_format,
            self.renderer.samples,
        );
    }
}

/// What every window does with an event: closes, or follows its new size. Returns whether
/// the event was one of those.
fn closed_or_resized(
    screen: Option<&mut Screen>,
    event_loop: &ActiveEventLoop,
    event: &WindowEvent,
) -> bool {
    match event {
        WindowEvent::CloseRequested => event_loop.exit(),
        WindowEvent::Resized(size) => {
            if let Some(screen) = screen {
                screen.resize(size.width, size.height);
            }
        }
        _ => return false,
    }
    true
}

/// How [`play`] plays.
#[derive(Clone, Debug, PartialEq)]
pub struct PlayOptions {
    /// How the window looks.
    pub look: ScreenLook,
    /// Start again from the beginning at the end.
    pub repeat: bool,
    /// Quit after this many seconds (for scripts and tests).
    pub exit_after: Option<f64>,
}

/// What [`play`] drew.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlayReport {
    /// Frames drawn.
    pub frames_drawn: u32,
    /// Seconds the window was open.
    pub seconds: f64,
    /// How far into the animation it got, in seconds.
    pub reached: f64,
}

/// Plays `playback` in a window in real time, with its audio, until the window closes (or
/// `exit_after`). `config` (the face's) and `registry` give the deformers `d` cycles through;
/// what a user should hear about (silent audio, a deformer that does not load) goes to
/// `notice`.
pub fn play(
    playback: Playback,
    config: ConfigFile,
    registry: &Registry,
    options: &PlayOptions,
    notice: &mut dyn FnMut(&str),
) -> Result<PlayReport, WindowError> {
    let exit_after = match options.exit_after {
        Some(seconds) => Some(
            Duration::try_from_secs_f64(seconds).map_err(|_| WindowError::ExitAfter(seconds))?,
        ),
        None => None,
    };
    let event_loop = event_loop()?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let mut deformers = vec![None];
    deformers.extend(
        registry
            .deformers()
            .iter()
            .map(|e| Some(e.info.name.clone())),
    );
    let audio = Soundtrack::new(playback.audio().map(PathBuf::from));
    let mut player = Player {
        playback,
        config,
        registry,
        deformers,
        deformer: 0,
        options,
        exit_after,
        screen: None,
        clock: Clock::default(),
        audio,
        frames_drawn: 0,
        opened: Instant::now(),
        fps: FpsMeter::default(),
        error: None,
        notice,
    };
    event_loop
        .run_app(&mut player)
        .map_err(|e| WindowError::Display(format!("the window's event loop failed: {e}")))?;
    player.audio.stop();
    if let Some(error) = player.error {
        return Err(error);
    }
    Ok(PlayReport {
        frames_drawn: player.frames_drawn,
        seconds: player.opened.elapsed().as_secs_f64(),
        reached: player.clock.now(),
    })
}

/// Frames per second over the last quarter second.
#[derive(Default)]
struct FpsMeter {
    window_start: Option<Instant>,
    frames: u32,
    fps: f64,
}

impl FpsMeter {
    /// Counts a frame; true when the rate was updated.
    fn tick(&mut self) -> bool {
        let start = *self.window_start.get_or_insert_with(Instant::now);
        self.frames += 1;
        let elapsed = start.elapsed().as_secs_f64();
        if elapsed >= 0.25 {
            self.fps = f64::from(self.frames) / elapsed;
            self.frames = 0;
            self.window_start = Some(Instant::now());
            return true;
        }
        false
    }
}

struct Player<'a> {
    playback: Playback,
    config: ConfigFile,
    registry: &'a Registry,
    deformers: Vec<Option<String>>,
    deformer: usize,
    options: &'a PlayOptions,
    exit_after: Option<Duration>,
    screen: Option<Screen>,
    clock: Clock,
    audio: Soundtrack,
    frames_drawn: u32,
    opened: Instant,
    fps: FpsMeter,
    error: Option<WindowError>,
    notice: &'a mut dyn FnMut(&str),
}

impl Player<'_> {
    fn duration(&self) -> f64 {
        self.playback.timing().duration()
    }

    fn seek(&mut self, time: f64) {
        let time = time.clamp(0.0, self.duration());
        let running = self.clock.running();
        self.clock.start_at(time);
        if running {
            self.audio.start(time);
        } else {
            self.clock.pause();
        }
    }

    fn toggle_pause(&mut self) {
        if self.clock.running() {
            self.clock.pause();
            self.audio.stop();
        } else {
            let now = self.clock.now();
            let time = if now >= self.duration() { 0.0 } else { now };
            self.clock.start_at(time);
            self.audio.start(time);
        }
    }

    /// Loads the face again with the next deformer for every region.
    fn cycle_deformer(&mut self) {
        for _ in 0..self.deformers.len() {
            self.deformer = (self.deformer + 1) % self.deformers.len();
            let options = LoadOptions {
                deformer: self.deformers[self.deformer]
                    .clone()
                    .map(|name| DeformerChoice { name, params: None }),
                ..LoadOptions::default()
            };
            let (check, face) = load_face(&self.config, self.registry, &options);
            match face {
                Some(face) => {
                    self.playback.set_face(face);
                    return;
                }
                None => {
                    let problem = check
                        .problems
                        .first()
                        .map(ToString::to_string)
                        .unwrap_or_default();
                    let message = format!(
                        "deformer {} does not load on this face: {problem}",
                        self.deformer_name()
                    );
                    (self.notice)(&message);
                }
            }
        }
    }

    fn deformer_name(&self) -> String {
        self.deformers[self.deformer]
            .clone()
            .unwrap_or_else(|| "the config's own".to_owned())
    }

    fn key(&mut self, key: &Key, event_loop: &ActiveEventLoop) {
        match key {
            Key::Named(NamedKey::Space) => self.toggle_pause(),
            Key::Named(NamedKey::ArrowLeft) => self.seek(self.clock.now() - 1.0),
            Key::Named(NamedKey::ArrowRight) => self.seek(self.clock.now() + 1.0),
            Key::Named(NamedKey::Escape) => event_loop.exit(),
            Key::Character(c) if c == "q" => event_loop.exit(),
            Key::Character(c) if c == "r" => self.seek(0.0),
            Key::Character(c) if c == "d" => self.cycle_deformer(),
            _ => {}
        }
    }

    /// The clock's time, wrapped or held at the end.
    fn time(&mut self) -> f64 {
        let time = self.clock.now();
        let duration = self.duration();
        if time < duration {
            return time;
        }
        if self.options.repeat {
            self.clock.start_at(0.0);
            self.audio.start(0.0);
            0.0
        } else {
            if self.clock.running() {
                self.clock.pause();
                self.audio.stop();
            }
            duration
        }
    }

    fn draw(&mut self) -> Result<(), WindowError> {
        self.audio.check();
        if let Some(message) = self.audio.take_notice() {
            (self.notice)(&message);
        }
        let time = self.time();
        let deformer = self.deformer_name();
        let pose = self.playback.pose_at(time)?;
        let Some(screen) = self.screen.as_mut() else {
            return Ok(());
        };
        if !screen.draw(pose) {
            return Ok(());
        }
        self.frames_drawn += 1;
        if self.fps.tick() {
            let timing = self.playback.timing();
            let title = format!(
                "xface — {time:.2} / {:.2} s · frame {} · {:.0} fps · deformer: {deformer}{}",
                timing.duration(),
                timing.frame_at(time),
                self.fps.fps,
                if self.clock.running() {
                    ""
                } else {
                    " · paused"
                }
            );
            screen.set_title(&title);
        }
        Ok(())
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, error: WindowError) {
        self.error = Some(error);
        event_loop.exit();
    }
}

impl ApplicationHandler for Player<'_> {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.screen.is_some() {
            return;
        }
        match Screen::open(event_loop, self.playback.face(), self.options.look) {
            Ok(screen) => {
                screen.request_redraw();
                self.screen = Some(screen);
                self.opened = Instant::now();
                self.clock.start_at(0.0);
                self.audio.start(0.0);
            }
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        if closed_or_resized(self.screen.as_mut(), event_loop, &event) {
            return;
        }
        match event {
            WindowEvent::KeyboardInput {
                event:
                    KeyEvent {
                        logical_key,
                        state: ElementState::Pressed,
                        ..
                    },
                ..
            } => self.key(&logical_key, event_loop),
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.draw() {
                    self.fail(event_loop, e);
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        if self
            .exit_after
            .is_some_and(|limit| self.opened.elapsed() >= limit)
        {
            event_loop.exit();
            return;
        }
        if let Some(screen) = &self.screen {
            screen.request_redraw();
        }
    }
}

/// Shows what is published to `stage` until the window is closed, the stage asks to quit, or
/// `keep_going` (called between frames, on this thread) says no; returns the frames drawn.
/// The faces are loaded with `registry` (their topology may change from one to the next); a
/// face that does not load is reported to `notice` and the last one stays; so is the first
/// frame shown.
pub fn show_stage(
    stage: Stage,
    registry: &Registry,
    size: (u32, u32),
    keep_going: &mut dyn FnMut() -> bool,
    notice: &mut dyn FnMut(&str),
) -> Result<u64, WindowError> {
    let event_loop = event_loop()?;
    let mut window = StageWindow {
        stage,
        registry,
        size,
        face: None,
        failed: None,
        screen: None,
        frames_drawn: 0,
        error: None,
        keep_going,
        notice,
    };
    event_loop
        .run_app(&mut window)
        .map_err(|e| WindowError::Display(format!("the window's event loop failed: {e}")))?;
    match window.error {
        Some(error) => Err(error),
        None => Ok(window.frames_drawn),
    }
}

struct StageWindow<'a> {
    stage: Stage,
    registry: &'a Registry,
    size: (u32, u32),
    /// The face drawn and its generation.
    face: Option<(u64, Face)>,
    /// A generation whose face did not load (reported once, not tried again).
    failed: Option<u64>,
    screen: Option<Screen>,
    frames_drawn: u64,
    error: Option<WindowError>,
    keep_going: &'a mut dyn FnMut() -> bool,
    notice: &'a mut dyn FnMut(&str),
}

impl StageWindow<'_> {
    /// Loads the face the stage shows now, when it changed (its topology may differ).
    fn follow_face(&mut self, event_loop: &ActiveEventLoop) -> Result<(), WindowError> {
        let (generation, config) = self.stage.face();
        if self.face.as_ref().is_some_and(|(g, _)| *g == generation)
            || self.failed == Some(generation)
        {
            return Ok(());
        }
        self.failed = Some(generation);
        let loaded = open_face(config.as_deref(), self.registry, &LoadOptions::default())?;
        let look = ScreenLook {
            size: self.size,
            samples: 4,
            camera: config_camera(&loaded.file.config),
            background: super::DEFAULT_BACKGROUND,
        };
        // A new face may have another topology: its own window and renderer.
        self.screen = None;
        self.screen = Some(Screen::open(event_loop, &loaded.face, look)?);
        self.face = Some((generation, loaded.face));
        self.failed = None;
        Ok(())
    }

    fn draw(&mut self) {
        let (Some((generation, face)), Some(screen)) = (&self.face, self.screen.as_mut()) else {
            return;
        };
        let mut showing = self.stage.showing();
        screen.set_title(showing.title());
        let drawn = match showing.pose(*generation) {
            Some(pose) => screen.draw(pose),
            None => screen.draw(&face.rest_pose()),
        };
        if drawn {
            showing.drawn();
            self.frames_drawn += 1;
            if self.frames_drawn == 1 {
                // What a client driving the window waits for before it plays.
                (self.notice)("the window shows its first frame");
            }
        }
    }
}

impl ApplicationHandler for StageWindow<'_> {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if let Err(e) = self.follow_face(event_loop) {
            self.error = Some(e);
            event_loop.exit();
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        if closed_or_resized(self.screen.as_mut(), event_loop, &event) {
            return;
        }
        if let WindowEvent::RedrawRequested = event {
            self.draw();
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        if self.stage.quitting() || !(self.keep_going)() {
            event_loop.exit();
            return;
        }
        if let Err(e) = self.follow_face(event_loop) {
            (self.notice)(&format!("the window cannot show the new face: {e}"));
        }
        if self.stage.dirty()
            && let Some(screen) = &self.screen
        {
            screen.request_redraw();
        }
        event_loop.set_control_flow(ControlFlow::WaitUntil(
            Instant::now() + Duration::from_millis(5),
        ));
    }
}
