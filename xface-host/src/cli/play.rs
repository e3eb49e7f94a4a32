//! `xface play`: the face animated in a window, in real time, with the audio.
//!
//! Keys: space pause/resume, ←/→ seek 1 s, r rewind, d cycle the deformer of every region
//! (the config's own, then each registered deformer) on the same animation, q or Esc quit.
//! The title shows time, frame, frames per second and the deformer.
//!
//! The clock is the wall clock from the moment the audio started (at the offset it was
//! started from), and the audio is restarted at the clock's time on every seek or resume, so
//! picture and sound stay together. Audio plays through `ffplay` (part of ffmpeg); without it,
//! or without an audio device, the face plays silently after one notice.

use std::path::PathBuf;
use std::process::{Child, Command, ExitCode, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, KeyEvent, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};
use xface_host::animation::FaceState;
use xface_host::config::{ConfigFile, DeformerChoice};
use xface_host::face::{Face, LoadOptions, Pose, load_face};
use xface_host::plugins::Registry;
use xface_host::render::{Camera, FaceRenderer, Gpu, Targets};

use super::read_config;
use super::render::{AnimationArgs, Job, prepare};

#[derive(clap::Args, Debug)]
pub struct PlayArgs {
    #[command(flatten)]
    pub animation: AnimationArgs,
    /// Start again from the beginning at the end.
    #[arg(long = "loop")]
    pub repeat: bool,
    /// Quit after this many seconds (for scripts and tests); prints what was drawn.
    #[arg(long, value_name = "SECONDS")]
    pub exit_after: Option<f64>,
}

pub fn run(args: PlayArgs, registry: &Registry) -> anyhow::Result<ExitCode> {
    if std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() {
        bail!(
            "no display (neither DISPLAY nor WAYLAND_DISPLAY is set): `xface play` needs a window; render to a file instead with `xface render … -o out.mp4` (or run under `xvfb-run`)"
        );
    }
    let scratch = tempfile::tempdir().context("a temporary folder for the speech")?;
    let job = prepare(&args.animation, &scratch.path().join("speech"), registry)?;
    let config = read_config(args.animation.face.as_deref())?;
    let mut deformers = vec![None];
    deformers.extend(
        registry
            .deformers()
            .iter()
            .map(|e| Some(e.info.name.clone())),
    );
    let event_loop = EventLoop::new().map_err(|e| {
        anyhow::anyhow!(
            "cannot open the display ({e}); render to a file with `xface render` instead"
        )
    })?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let wav = job.wav.clone();
    let mut player = Player {
        job,
        config,
        registry: registry.clone(),
        deformers,
        deformer: 0,
        size: args.animation.size,
        samples: args.animation.msaa,
        background: args.animation.background,
        repeat: args.repeat,
        exit_after: args.exit_after.map(Duration::from_secs_f64),
        window: None,
        clock: Clock::default(),
        audio: Audio::new(wav),
        state: FaceState::new(),
        pose: None,
        frames_drawn: 0,
        opened: Instant::now(),
        fps: FpsMeter::default(),
        error: None,
    };
    event_loop
        .run_app(&mut player)
        .context("the window's event loop failed")?;
    player.audio.stop();
    if let Some(error) = player.error {
        return Err(error);
    }
    let seconds = player.opened.elapsed().as_secs_f64();
    println!(
        "played {} frames in {seconds:.2} s ({:.1} fps), up to {:.3} s of the animation",
        player.frames_drawn,
        f64::from(player.frames_drawn) / seconds.max(1e-9),
        player.clock.now()
    );
    Ok(ExitCode::SUCCESS)
}

/// Wall-clock animation time that can pause and jump.
#[derive(Default)]
struct Clock {
    offset: f64,
    started: Option<Instant>,
}

impl Clock {
    fn now(&self) -> f64 {
        self.offset + self.started.map_or(0.0, |s| s.elapsed().as_secs_f64())
    }

    fn running(&self) -> bool {
        self.started.is_some()
    }

    fn start_at(&mut self, time: f64) {
        self.offset = time.max(0.0);
        self.started = Some(Instant::now());
    }

    fn pause(&mut self) {
        self.offset = self.now();
        self.started = None;
    }
}

/// The soundtrack, played by `ffplay` from a given time.
pub struct Audio {
    wav: Option<PathBuf>,
    child: Option<Child>,
    silent: bool,
}

impl Audio {
    pub fn new(wav: Option<PathBuf>) -> Audio {
        Audio {
            wav,
            child: None,
            silent: false,
        }
    }

    pub fn start(&mut self, time: f64) {
        self.stop();
        let Some(wav) = self.wav.as_ref().filter(|_| !self.silent) else {
            return;
        };
        let spawned = Command::new("ffplay")
            .args(["-nodisp", "-autoexit", "-loglevel", "error", "-ss"])
            .arg(format!("{time:.3}"))
            .arg(wav)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn();
        match spawned {
            Ok(child) => self.child = Some(child),
            Err(_) => self.go_silent("no audio player (ffplay, from ffmpeg) was found"),
        }
    }

    /// Notices an audio player that died at once (no audio device).
    pub fn check(&mut self) {
        let Some(child) = self.child.as_mut() else {
            return;
        };
        if let Ok(Some(status)) = child.try_wait()
            && !status.success()
        {
            let mut reason = String::new();
            if let Some(mut stderr) = child.stderr.take() {
                let _ = std::io::Read::read_to_string(&mut stderr, &mut reason);
            }
            self.child = None;
            let reason = reason
                .lines()
                .last()
                .unwrap_or("no audio device")
                .to_owned();
            self.go_silent(&format!("the audio could not play ({reason})"));
        }
    }

    fn go_silent(&mut self, why: &str) {
        if !self.silent {
            eprintln!("notice: {why}; playing silently");
        }
        self.silent = true;
    }

    pub fn stop(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// Frames per second over the last second.
#[derive(Default)]
struct FpsMeter {
    window_start: Option<Instant>,
    frames: u32,
    fps: f64,
}

impl FpsMeter {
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

/// A window and what draws a face into it (shared with `xface serve --window`).
pub struct Screen {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    view_format: wgpu::TextureFormat,
    gpu: Gpu,
    renderer: FaceRenderer,
    targets: Targets,
}

impl Screen {
    /// Opens a window of `size` drawing `face`.
    pub fn open(
        event_loop: &ActiveEventLoop,
        face: &Face,
        size: (u32, u32),
        samples: u32,
        camera: Option<Camera>,
        background: [f32; 3],
    ) -> anyhow::Result<Screen> {
        let (width, height) = size;
        let attributes = Window::default_attributes()
            .with_title("xface")
            .with_inner_size(winit::dpi::PhysicalSize::new(width, height));
        let window = Arc::new(
            event_loop
                .create_window(attributes)
                .context("cannot open a window")?,
        );
        let instance = Gpu::instance(wgpu::Backends::all());
        let surface = instance
            .create_surface(window.clone())
            .context("cannot draw into the window")?;
        let gpu = Gpu::new(instance, Some(&surface))?;
        let size = window.inner_size();
        let (width, height) = (size.width.max(1), size.height.max(1));
        let mut config = surface
            .get_default_config(&gpu.adapter, width, height)
            .context("the window cannot be drawn by this adapter")?;
        let view_format = config.format.add_srgb_suffix();
        config.view_formats = vec![view_format];
        config.present_mode = wgpu::PresentMode::AutoVsync;
        surface.configure(&gpu.device, &config);
        let aspect = width as f32 / height as f32;
        let renderer =
            FaceRenderer::new(&gpu, face, view_format, samples, camera, background, aspect)?;
        let targets = Targets::new(&gpu.device, width, height, view_format, samples);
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
    pub fn draw(&mut self, pose: &Pose) -> bool {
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
                label: Some("play"),
            });
        match &self.targets.msaa {
            Some(msaa) => {
                self.renderer
                    .encode(&mut encoder, msaa, Some(&view), &self.targets.depth)
            }
            None => self
                .renderer
                .encode(&mut encoder, &view, None, &self.targets.depth),
        }
        self.gpu.queue.submit([encoder.finish()]);
        self.gpu.queue.present(frame);
        true
    }

    /// Shows `title` in the window's title bar.
    pub fn set_title(&self, title: &str) {
        self.window.set_title(title);
    }

    /// Asks for a redraw event.
    pub fn request_redraw(&self) {
        self.window.request_redraw();
    }

    /// Follows the window's new size.
    pub fn resize(&mut self, width: u32, height: u32) {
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

struct Player {
    job: Job,
    config: ConfigFile,
    registry: Registry,
    deformers: Vec<Option<String>>,
    deformer: usize,
    size: (u32, u32),
    samples: u32,
    background: [f32; 3],
    repeat: bool,
    exit_after: Option<Duration>,
    window: Option<Screen>,
    clock: Clock,
    audio: Audio,
    state: FaceState,
    pose: Option<Pose>,
    frames_drawn: u32,
    opened: Instant,
    fps: FpsMeter,
    error: Option<anyhow::Error>,
}

impl Player {
    fn open(&mut self, event_loop: &ActiveEventLoop) -> anyhow::Result<Screen> {
        Screen::open(
            event_loop,
            &self.job.face,
            self.size,
            self.samples,
            self.job.camera,
            self.background,
        )
    }

    fn seek(&mut self, time: f64) {
        let time = time.clamp(0.0, self.job.duration);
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
            let time = if self.clock.now() >= self.job.duration {
                0.0
            } else {
                self.clock.now()
            };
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
            let (check, face) = load_face(&self.config, &self.registry, &options);
            match face {
                Some(face) => {
                    self.job.face = face;
                    self.pose = None;
                    return;
                }
                None => eprintln!(
                    "notice: deformer {} does not load on this face: {}",
                    self.deformer_name(),
                    check
                        .problems
                        .first()
                        .map(ToString::to_string)
                        .unwrap_or_default()
                ),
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

    fn draw(&mut self) -> anyhow::Result<()> {
        self.audio.check();
        let mut time = self.clock.now();
        if time >= self.job.duration {
            if self.repeat {
                self.clock.start_at(0.0);
                self.audio.start(0.0);
                time = 0.0;
            } else if self.clock.running() {
                self.clock.pause();
                self.audio.stop();
                time = self.job.duration;
            }
        }
        let deformer = self.deformer_name();
        let face = &self.job.face;
        let pose = self.pose.get_or_insert_with(|| face.rest_pose());
        self.state.clear();
        self.job.source.sample(time, &mut self.state)?;
        face.deform_state(&self.state, pose);
        let Some(screen) = self.window.as_mut() else {
            return Ok(());
        };
        if !screen.draw(pose) {
            return Ok(());
        }
        self.frames_drawn += 1;
        if self.fps.tick() {
            let title = format!(
                "xface — {time:.2} / {:.2} s · frame {} · {:.0} fps · deformer: {}{}",
                self.job.duration,
                (time * self.job.fps).floor(),
                self.fps.fps,
                deformer,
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

    fn resize(&mut self, width: u32, height: u32) {
        if let Some(screen) = self.window.as_mut() {
            screen.resize(width, height);
        }
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, error: anyhow::Error) {
        self.error = Some(error);
        event_loop.exit();
    }
}

impl ApplicationHandler for Player {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.window.is_some() {
            return;
        }
        match self.open(event_loop) {
            Ok(screen) => {
                screen.request_redraw();
                self.window = Some(screen);
                self.opened = Instant::now();
                self.clock.start_at(0.0);
                self.audio.start(0.0);
            }
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => self.resize(size.width, size.height),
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
        if let Some(screen) = &self.window {
            screen.request_redraw();
        }
    }
}
