//! The wgpu side: one pipeline that draws a [`Scene`] into any colour target, offscreen (read
//! back to RGBA) or a window's surface.
//!
//! Per frame only the corner positions and normals (one buffer, rewritten in place) and a
//! small uniform block change; nothing is allocated once the first frame is drawn. Output is
//! deterministic for a given build and adapter: no time-dependent state, fixed MSAA.

use std::path::Path;
use std::time::{Duration, Instant};

use glam::{Mat4, Vec2, Vec3};
use wgpu::util::DeviceExt;

use super::scene::{Camera, DynamicVertex, MAX_SHININESS, Scene, StaticVertex, srgb_to_linear};
use crate::face::{Face, Pose};

/// Why rendering could not start or a frame could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No GPU or software adapter.
    #[error(
        "no graphics adapter found ({0}); on a machine without a GPU install Mesa's software Vulkan driver: `sudo apt-get install mesa-vulkan-drivers` (lavapipe)"
    )]
    NoAdapter(String),
    /// The adapter refused a device.
    #[error("the graphics adapter gave no device: {0}")]
    Device(String),
    /// A texture could not be read.
    #[error("texture {path}: {reason}")]
    Texture {
        /// The image file.
        path: String,
        /// Why.
        reason: String,
    },
    /// Reading the frame back failed.
    #[error("reading the frame back failed: {0}")]
    Readback(String),
    /// A frame size the adapter cannot draw.
    #[error(
        "cannot draw {width}×{height} pixels: each side must be from 1 to {largest} on this adapter"
    )]
    Size {
        /// The width asked for.
        width: u32,
        /// The height asked for.
        height: u32,
        /// The adapter's largest side.
        largest: u32,
    },
    /// An image could not be written.
    #[error("{0}")]
    Write(String),
    /// An image larger than [`crate::limits::MAX_IMAGE_PIXELS`].
    #[error(
        "{what} of {width}×{height} pixels is over {} pixels (limits::MAX_IMAGE_PIXELS); ask for smaller pictures",
        crate::limits::MAX_IMAGE_PIXELS
    )]
    TooLarge {
        /// What the image is.
        what: &'static str,
        /// Its width.
        width: u64,
        /// Its height.
        height: u64,
    },
    /// A face with no triangle to draw (a mesh of no vertices).
    #[error("the face has no triangles to draw (its meshes have {vertices} vertices in all)")]
    NothingToDraw {
        /// Vertices of all its meshes.
        vertices: usize,
    },
}

/// An adapter with its device and queue.
pub struct Gpu {
    /// The instance (a window's surface is made from it).
    pub instance: wgpu::Instance,
    /// The adapter.
    pub adapter: wgpu::Adapter,
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
}

/// The environment variable that turns Mesa's Vulkan device-selection layer off (its own
/// `disable_environment`, in `VkLayer_MESA_device_select.json`).
pub(crate) const MESA_DEVICE_SELECT_OFF: &str = "NODEVICE_SELECT";

/// Whether Mesa's device-selection layer would print `error: XDG_RUNTIME_DIR is invalid or not
/// set in the environment.` when Vulkan lists its devices: it asks Wayland for the display's GPU
/// (wgpu enables the Wayland surface extension, and libwayland prints that line) even where
/// there is no Wayland session to ask — `XDG_RUNTIME_DIR` unset or not a folder, as for root on
/// a fresh machine. Then the layer has nothing to choose by, and a program may set
/// `NODEVICE_SELECT` to `1` before it starts a thread (`xface` does); unless the user
/// asked the layer for a device (`MESA_VK_DEVICE_SELECT`) or set the switch themselves.
pub fn mesa_device_select_is_noisy() -> bool {
    let no_session =
        std::env::var_os("XDG_RUNTIME_DIR").is_none_or(|dir| !std::path::Path::new(&dir).is_dir());
    no_session
        && std::env::var_os(MESA_DEVICE_SELECT_OFF).is_none()
        && std::env::var_os("MESA_VK_DEVICE_SELECT").is_none()
}

/// Turns Mesa's device-selection layer off where it would print its Wayland error
/// ([`mesa_device_select_is_noisy`]): for a program's `main` (the `xface` binary's, a bench's).
///
/// # Safety
/// It sets an environment variable: call it before the program starts any thread.
#[allow(unsafe_code)]
pub unsafe fn quiet_mesa_device_select() {
    if mesa_device_select_is_noisy() {
        // SAFETY: no other thread reads the environment yet (this function's contract).
        unsafe { std::env::set_var(MESA_DEVICE_SELECT_OFF, "1") };
    }
}

impl Gpu {
    /// An instance of `backends`, or those `WGPU_BACKEND` names when it is set.
    pub(crate) fn instance(backends: wgpu::Backends) -> wgpu::Instance {
        let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        if std::env::var_os("WGPU_BACKEND").is_none() {
            descriptor.backends = backends;
        }
        wgpu::Instance::new(descriptor)
    }

    /// A device for offscreen work: Vulkan first (a GPU, or lavapipe on the CPU), then GL
    /// (only tried when Vulkan has no adapter, as probing EGL is noisy on a headless box).
    pub(crate) fn headless() -> Result<Gpu, RenderError> {
        Gpu::new(
            Gpu::instance(wgpu::Backends::VULKAN | wgpu::Backends::METAL | wgpu::Backends::DX12),
            None,
        )
        .or_else(|_| Gpu::new(Gpu::instance(wgpu::Backends::GL), None))
    }

    /// An adapter (able to present to `surface`, when given) and its device.
    pub(crate) fn new(
        instance: wgpu::Instance,
        surface: Option<&wgpu::Surface<'_>>,
    ) -> Result<Gpu, RenderError> {
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: surface,
            ..Default::default()
        }))
        .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("xface"),
            required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
            ..Default::default()
        }))
        .map_err(|e| RenderError::Device(e.to_string()))?;
        Ok(Gpu {
            instance,
            adapter,
            device,
            queue,
        })
    }

    /// The adapter's name and backend, e.g. `llvmpipe (LLVM 19.1.7, 256 bits) (Vulkan)`.
    pub(crate) fn adapter_name(&self) -> String {
        let info = self.adapter.get_info();
        format!("{} ({:?})", info.name, info.backend)
    }
}

/// The uniform block of a frame (`Frame` in the shader).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct FrameUniforms {
    view_projection: [[f32; 4]; 4],
    model: [[f32; 4]; 4],
    eye: [f32; 4],
    key_direction: [f32; 4],
    fill_direction: [f32; 4],
    lights: [f32; 4],
}

/// Depth format of every target. 16 bits are enough between the near and far planes the
/// camera puts around the face (`Camera::view_projection`: a step of about 1e-4 of the face's
/// radius at its distance, far finer than the gap between a lid and its eyeball), and half the
/// memory a software renderer clears, tests and writes for each of the four samples a pixel.
const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth16Unorm;

/// Draws a face's scene with one pipeline.
pub struct FaceRenderer {
    scene: Scene,
    camera: Camera,
    radius: f32,
    background: wgpu::Color,
    /// One pipeline per kind of draw the scene has ([`DrawKind`]).
    pipelines: Vec<(DrawKind, wgpu::RenderPipeline)>,
    frame_buffer: wgpu::Buffer,
    frame_group: wgpu::BindGroup,
    material_groups: Vec<wgpu::BindGroup>,
    static_buffer: wgpu::Buffer,
    index_buffer: wgpu::Buffer,
    dynamic_buffer: wgpu::Buffer,
    dynamic: Vec<DynamicVertex>,
    /// Samples per pixel of the targets it draws into.
    pub samples: u32,
}

impl FaceRenderer {
    /// The renderer of `face` into targets of `format` with `samples` per pixel; `camera`
    /// defaults to [`Camera::framing`]; `background` is sRGB.
    pub(crate) fn new(
        gpu: &Gpu,
        face: &Face,
        format: wgpu::TextureFormat,
        samples: u32,
        camera: Option<Camera>,
        background: [f32; 3],
        aspect: f32,
    ) -> Result<FaceRenderer, RenderError> {
        let device = &gpu.device;
        let scene = Scene::new(face);
        if scene.indices.is_empty() || scene.corners.is_empty() {
            let vertices = face.meshes.iter().map(|m| m.positions.len()).sum();
            return Err(RenderError::NothingToDraw { vertices });
        }
        let camera = camera.unwrap_or_else(|| Camera::framing(scene.framed, aspect));
        let radius = 0.5 * (scene.bounds.1 - scene.bounds.0).length();
        let shader = device.create_shader_module(wgpu::include_wgsl!("face.wgsl"));
        let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame"),
            entries: &[uniform_entry(0)],
        });
        let material_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("material"),
            entries: &[
                uniform_entry(0),
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("face"),
            bind_group_layouts: &[Some(&frame_layout), Some(&material_layout)],
            immediate_size: 0,
        });
        let mut kinds: Vec<DrawKind> = scene
            .draws
            .iter()
            .map(|draw| DrawKind::of(draw, &scene))
            .collect();
        kinds.sort_unstable();
        kinds.dedup();
        let pipelines = kinds
            .into_iter()
            .map(|kind| {
                let pipeline = create_pipeline(device, &layout, &shader, format, samples, kind);
                (kind, pipeline)
            })
            .collect();
        let frame_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame"),
            size: std::mem::size_of::<FrameUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let frame_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("frame"),
            layout: &frame_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: frame_buffer.as_entire_binding(),
            }],
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let mut material_groups = Vec::new();
        for material in &scene.materials {
            let view = match &material.texture {
                Some(path) => load_texture(gpu, path)?,
                None => white_texture(gpu),
            };
            let params = [
                material.specular,
                0.0,
                1.0 / (1.0 + material.scatter),
                material.scatter,
            ];
            let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("material"),
                contents: bytemuck::cast_slice(&params),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            material_groups.push(device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("material"),
                layout: &material_layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: buffer.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(&view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: wgpu::BindingResource::Sampler(&sampler),
                    },
                ],
            }));
        }
        let static_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("corners"),
            contents: bytemuck::cast_slice(&scene.statics),
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
        });
        let index_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("triangles"),
            contents: bytemuck::cast_slice(&scene.indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        let dynamic_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("positions"),
            size: (scene.corners.len().max(1) * std::mem::size_of::<DynamicVertex>()) as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        // A linear target stores what the shader encodes: the background as given, in sRGB.
        let [r, g, b] = background.map(|c| {
            f64::from(if format.is_srgb() {
                srgb_to_linear(c)
            } else {
                c
            })
        });
        Ok(FaceRenderer {
            dynamic: Vec::with_capacity(scene.corners.len()),
            scene,
            camera,
            radius,
            background: wgpu::Color { r, g, b, a: 1.0 },
            pipelines,
            frame_buffer,
            frame_group,
            material_groups,
            static_buffer,
            index_buffer,
            dynamic_buffer,
            samples,
        })
    }

    /// The camera in use.
    pub(crate) fn camera(&self) -> Camera {
        self.camera
    }

    /// Looks through another camera from the next draw on (an editor's orbiting view).
    pub(crate) fn set_camera(&mut self, camera: Camera) {
        self.camera = camera;
    }

    /// The view-projection matrix the next draw uses, for an image of `aspect` = width /
    /// height (to pick a vertex under the mouse, or mark one).
    pub(crate) fn view_projection(&self, aspect: f32) -> Mat4 {
        self.camera.view_projection(aspect, self.radius)
    }

    /// Paints every face vertex in a linear colour (a heat map, say), or back to the face's own
    /// colours with `None`; untextured surfaces only show it fully.
    pub fn set_colors(&mut self, gpu: &Gpu, colors: Option<&[[f32; 3]]>) {
        let statics: Vec<StaticVertex> = match colors {
            Some(colors) => self
                .scene
                .corners
                .iter()
                .zip(&self.scene.statics)
                .map(|(&v, s)| StaticVertex {
                    uv: s.uv,
                    color: colors.get(v as usize).copied().unwrap_or(s.color),
                })
                .collect(),
            None => self.scene.statics.clone(),
        };
        gpu.queue
            .write_buffer(&self.static_buffer, 0, bytemuck::cast_slice(&statics));
    }

    /// Uploads a pose (positions, normals, the head's rotation) for the next draw.
    pub(crate) fn update(&mut self, gpu: &Gpu, pose: &Pose, aspect: f32) {
        self.scene.gather(pose, &mut self.dynamic);
        gpu.queue
            .write_buffer(&self.dynamic_buffer, 0, bytemuck::cast_slice(&self.dynamic));
        let uniforms = FrameUniforms {
            view_projection: self.view_projection(aspect).to_cols_array_2d(),
            model: head_transform(pose).to_cols_array_2d(),
            eye: self.camera.eye.extend(1.0).to_array(),
            key_direction: Vec3::new(-0.45, 0.55, 0.75)
                .normalize()
                .extend(0.0)
                .to_array(),
            fill_direction: Vec3::new(0.7, 0.05, 0.55)
                .normalize()
                .extend(0.0)
                .to_array(),
            lights: [0.85, 0.3, 0.12, 0.0],
        };
        gpu.queue
            .write_buffer(&self.frame_buffer, 0, bytemuck::bytes_of(&uniforms));
    }

    /// The pixels of a `width`×`height` frame that `pose` can cover, a pixel to spare on each
    /// side; `None` when some of the face is at or behind the eye (its projection is unbounded),
    /// when `pose` is not of this face, or when the frame has no pixels.
    pub fn pixel_bounds(&self, pose: &Pose, (width, height): (u32, u32)) -> Option<PixelRect> {
        if width == 0 || height == 0 {
            return None;
        }
        let transform = self.view_projection(width as f32 / height as f32) * head_transform(pose);
        let mut lo = Vec2::INFINITY;
        let mut hi = Vec2::NEG_INFINITY;
        for &vertex in &self.scene.corners {
            let position = Vec3::from(*pose.positions.get(vertex as usize)?);
            let clip = transform * position.extend(1.0);
            if clip.w.is_nan() || clip.w <= 0.0 {
                return None;
            }
            let ndc = clip.truncate().truncate() / clip.w;
            lo = lo.min(ndc);
            hi = hi.max(ndc);
        }
        // Normalised device coordinates to pixels, y down; a sample at (x, y) is in pixel
        // (floor x, floor y).
        let size = Vec2::new(width as f32, height as f32);
        let to_pixels = |ndc: Vec2| Vec2::new(ndc.x + 1.0, 1.0 - ndc.y) * 0.5 * size;
        let (first, last) = (
            to_pixels(Vec2::new(lo.x, hi.y)),
            to_pixels(Vec2::new(hi.x, lo.y)),
        );
        let span = |first: f32, last: f32, side: u32| {
            let start = (first.floor() - 1.0).clamp(0.0, (side - 1) as f32) as u32;
            let end = (last.floor() + 2.0).clamp((start + 1) as f32, side as f32) as u32;
            (start, end - start)
        };
        let (x, width) = span(first.x, last.x, width);
        let (y, height) = span(first.y, last.y, height);
        Some(PixelRect {
            x,
            y,
            width,
            height,
        })
    }

    /// Records the draw: clears `color` (resolving into `resolve` when multisampled) and
    /// `depth`, then draws every surface. `viewport` is where the whole frame lies in the
    /// targets (x, y, width, height): off their corner when they hold only a part of it;
    /// `None` when they are the frame.
    pub(crate) fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        color: &wgpu::TextureView,
        resolve: Option<&wgpu::TextureView>,
        depth: &wgpu::TextureView,
        viewport: Option<[f32; 4]>,
    ) {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("face"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: color,
                depth_slice: None,
                resolve_target: resolve,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(self.background),
                    // The multisampled samples are needed only to resolve them.
                    store: if resolve.is_some() {
                        wgpu::StoreOp::Discard
                    } else {
                        wgpu::StoreOp::Store
                    },
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            ..Default::default()
        });
        if let Some([x, y, width, height]) = viewport {
            pass.set_viewport(x, y, width, height, 0.0, 1.0);
        }
        pass.set_bind_group(0, &self.frame_group, &[]);
        pass.set_vertex_buffer(0, self.dynamic_buffer.slice(..));
        pass.set_vertex_buffer(1, self.static_buffer.slice(..));
        pass.set_index_buffer(self.index_buffer.slice(..), wgpu::IndexFormat::Uint32);
        let mut current = None;
        for draw in &self.scene.draws {
            let kind = DrawKind::of(draw, &self.scene);
            if current != Some(kind)
                && let Some((_, pipeline)) = self.pipelines.iter().find(|(k, _)| *k == kind)
            {
                pass.set_pipeline(pipeline);
                current = Some(kind);
            }
            pass.set_bind_group(1, &self.material_groups[draw.material], &[]);
            pass.draw_indexed(draw.first..draw.first + draw.count, 0, 0..1);
        }
    }
}

/// Where `pose` puts the head: turned about its pivot, or where it is.
fn head_transform(pose: &Pose) -> Mat4 {
    match pose.head {
        Some((rotation, pivot)) => {
            let pivot = Vec3::from(pivot);
            Mat4::from_translation(pivot)
                * Mat4::from_mat3(rotation)
                * Mat4::from_translation(-pivot)
        }
        None => Mat4::IDENTITY,
    }
}

/// A rectangle of a frame's pixels, from its top-left corner.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelRect {
    /// Its left column.
    pub x: u32,
    /// Its top row.
    pub y: u32,
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
}

impl PixelRect {
    /// The whole of a frame of `width`×`height` pixels.
    pub fn whole((width, height): (u32, u32)) -> PixelRect {
        PixelRect {
            x: 0,
            y: 0,
            width,
            height,
        }
    }

    /// The smallest rectangle holding both.
    pub fn union(self, other: PixelRect) -> PixelRect {
        let (x, y) = (self.x.min(other.x), self.y.min(other.y));
        let right = (self.x.saturating_add(self.width)).max(other.x.saturating_add(other.width));
        let bottom = (self.y.saturating_add(self.height)).max(other.y.saturating_add(other.height));
        PixelRect {
            x,
            y,
            width: right - x,
            height: bottom - y,
        }
    }

    /// Its part inside a frame of `width`×`height` pixels (at least one pixel).
    fn within(self, (width, height): (u32, u32)) -> PixelRect {
        let x = self.x.min(width - 1);
        let y = self.y.min(height - 1);
        PixelRect {
            x,
            y,
            width: self.width.clamp(1, width - x),
            height: self.height.clamp(1, height - y),
        }
    }
}

fn uniform_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// What a draw needs of its pipeline: each kind is its own pipeline, its shader specialised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct DrawKind {
    /// Back faces culled: a closed outward part, or one the config says is seen from outside
    /// only ([`super::scene::Draw::cull`]); not rasterising them is less of what lavapipe
    /// spends a frame on.
    cull: bool,
    /// Its material has a texture.
    textured: bool,
    /// Its material's shininess, a constant of the shader: raising to it takes a few
    /// multiplications where a `pow` of a uniform took a tenth of a frame's time on lavapipe.
    shininess: u32,
}

impl DrawKind {
    fn of(draw: &super::scene::Draw, scene: &Scene) -> DrawKind {
        let material = &scene.materials[draw.material];
        DrawKind {
            cull: draw.cull,
            textured: material.texture.is_some(),
            shininess: material.shininess.min(MAX_SHININESS),
        }
    }
}

fn create_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    shader: &wgpu::ShaderModule,
    format: wgpu::TextureFormat,
    samples: u32,
    kind: DrawKind,
) -> wgpu::RenderPipeline {
    let flag = |on: bool| if on { 1.0 } else { 0.0 };
    let constants = [
        ("TEXTURED", flag(kind.textured)),
        ("ENCODE_SRGB", flag(!format.is_srgb())),
        ("SHININESS", f64::from(kind.shininess)),
    ];
    let dynamic = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
    let statics = wgpu::vertex_attr_array![2 => Float32x2, 3 => Float32x3];
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("face"),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module: shader,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[
                Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<DynamicVertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &dynamic,
                }),
                Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<StaticVertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &statics,
                }),
            ],
        },
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::TriangleList,
            cull_mode: kind.cull.then_some(wgpu::Face::Back),
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: wgpu::MultisampleState {
            count: samples,
            ..Default::default()
        },
        fragment: Some(wgpu::FragmentState {
            module: shader,
            entry_point: Some("fs_main"),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &constants,
                ..Default::default()
            },
            targets: &[Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

fn white_texture(gpu: &Gpu) -> wgpu::TextureView {
    texture_from_rgba(gpu, 1, 1, &[255; 4])
}

fn load_texture(gpu: &Gpu, path: &Path) -> Result<wgpu::TextureView, RenderError> {
    let failed = |reason: String| RenderError::Texture {
        path: path.display().to_string(),
        reason,
    };
    let bytes = crate::files::read_input(path).map_err(|e| failed(e.to_string()))?;
    let image = image::load_from_memory(&bytes)
        .map_err(|e| failed(e.to_string()))?
        .to_rgba8();
    let largest = gpu.device.limits().max_texture_dimension_2d;
    if image.width() > largest || image.height() > largest {
        return Err(failed(format!(
            "{} × {} pixels; this adapter takes at most {largest} a side",
            image.width(),
            image.height()
        )));
    }
    Ok(texture_from_rgba(
        gpu,
        image.width(),
        image.height(),
        image.as_raw(),
    ))
}

fn texture_from_rgba(gpu: &Gpu, width: u32, height: u32, rgba: &[u8]) -> wgpu::TextureView {
    let texture = gpu.device.create_texture_with_data(
        &gpu.queue,
        &texture_2d(
            "diffuse",
            (width, height),
            1,
            wgpu::TextureFormat::Rgba8UnormSrgb,
            wgpu::TextureUsages::TEXTURE_BINDING,
        ),
        wgpu::util::TextureDataOrder::LayerMajor,
        rgba,
    );
    texture.create_view(&Default::default())
}

/// A 2D texture of one mip level.
fn texture_2d(
    label: &'static str,
    (width, height): (u32, u32),
    samples: u32,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::TextureDescriptor<'static> {
    wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: samples,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    }
}

/// A colour/depth target pair of one size (multisampled colour when `samples > 1`).
pub struct Targets {
    /// The multisampled colour target, when multisampling.
    pub msaa: Option<wgpu::TextureView>,
    /// The depth target.
    pub depth: wgpu::TextureView,
}

impl Targets {
    /// Targets for drawing `width`×`height` pixels of `format`.
    pub(crate) fn new(
        device: &wgpu::Device,
        width: u32,
        height: u32,
        format: wgpu::TextureFormat,
        samples: u32,
    ) -> Targets {
        let texture = |format, usage| {
            device
                .create_texture(&texture_2d(
                    "target",
                    (width, height),
                    samples,
                    format,
                    usage,
                ))
                .create_view(&Default::default())
        };
        Targets {
            msaa: (samples > 1).then(|| texture(format, wgpu::TextureUsages::RENDER_ATTACHMENT)),
            depth: texture(DEPTH, wgpu::TextureUsages::RENDER_ATTACHMENT),
        }
    }
}

/// Headless rendering: a face drawn into a texture and read back as RGBA8 (sRGB) rows.
pub struct Offscreen {
    /// The GPU.
    pub gpu: Gpu,
    renderer: FaceRenderer,
    /// The part of the frame drawn, and the targets of its size.
    drawn: Drawn,
    /// Two, each of a whole frame, so that one frame is drawn into one while the other is read.
    readbacks: [wgpu::Buffer; 2],
    /// The frames submitted and not yet read, oldest first.
    in_flight: std::collections::VecDeque<InFlight>,
    /// The read-back buffer the next frame is copied into.
    next: usize,
    width: u32,
    height: u32,
    /// The background as the frame's bytes (the clear colour of its linear target).
    background: [u8; 4],
    /// The last frame read; outside the drawn part, the background.
    pixels: Vec<u8>,
    times: DrawTimes,
}

/// The rectangle of the frame an offscreen renderer draws, with targets of its size.
struct Drawn {
    region: PixelRect,
    targets: Targets,
    resolved: wgpu::Texture,
    resolved_view: wgpu::TextureView,
    /// Bytes per row of a read-back: the region's width, padded as a copy needs.
    padded_row: u32,
}

impl Drawn {
    fn new(device: &wgpu::Device, region: PixelRect, samples: u32) -> Drawn {
        let PixelRect { width, height, .. } = region;
        let resolved = device.create_texture(&texture_2d(
            "frame",
            (width, height),
            1,
            OFFSCREEN_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        ));
        Drawn {
            region,
            targets: Targets::new(device, width, height, OFFSCREEN_FORMAT, samples),
            resolved_view: resolved.create_view(&Default::default()),
            resolved,
            padded_row: padded_row(width),
        }
    }
}

/// Bytes per row of `width` RGBA8 pixels copied into a buffer (rows start 256-byte aligned).
fn padded_row(width: u32) -> u32 {
    (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT
}

/// A frame submitted to the GPU, its pixels on their way into a read-back buffer.
struct InFlight {
    buffer: usize,
    submission: wgpu::SubmissionIndex,
    mapped: std::sync::mpsc::Receiver<Result<(), wgpu::BufferAsyncError>>,
}

/// Where an offscreen renderer's time went, summed over the frames it drew.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DrawTimes {
    /// Frames drawn.
    pub frames: u32,
    /// Uploading the pose and recording the commands.
    pub upload: Duration,
    /// Waiting for the GPU: the draw, the MSAA resolve and the copy into the read-back buffer
    /// (less what it drew while the caller was busy, when frames are drawn ahead with
    /// [`Offscreen::render_ahead`]), including a submission's wait for the frame before it.
    pub gpu: Duration,
    /// Copying the mapped pixels out.
    pub read_back: Duration,
}

/// Colour format of offscreen frames: linear (UNORM), the shader writing sRGB values itself,
/// once per fragment, which on lavapipe costs less than an sRGB target's conversion per
/// sample. The multisampled edges are then resolved between sRGB values rather than linear
/// ones.
const OFFSCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// How a frame looks, beyond the face.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Background colour, sRGB.
    pub background: [f32; 3],
    /// Samples per pixel: 4 (MSAA, the default) or 1.
    pub samples: u32,
    /// The camera; `None` frames the face ([`Camera::framing`]).
    pub camera: Option<Camera>,
}

impl Default for View {
    fn default() -> Self {
        View {
            width: 640,
            height: 640,
            background: super::DEFAULT_BACKGROUND,
            samples: 4,
            camera: None,
        }
    }
}

impl Offscreen {
    /// An offscreen renderer of `face`.
    pub fn new(face: &Face, view: View) -> Result<Offscreen, RenderError> {
        let View {
            width,
            height,
            background,
            samples,
            camera,
        } = view;
        let gpu = Gpu::headless()?;
        let largest = gpu.device.limits().max_texture_dimension_2d;
        if !(1..=largest).contains(&width) || !(1..=largest).contains(&height) {
            return Err(RenderError::Size {
                width,
                height,
                largest,
            });
        }
        let aspect = width as f32 / height as f32;
        let renderer = FaceRenderer::new(
            &gpu,
            face,
            OFFSCREEN_FORMAT,
            samples,
            camera,
            background,
            aspect,
        )?;
        let drawn = Drawn::new(&gpu.device, PixelRect::whole((width, height)), samples);
        let readbacks = [0, 1].map(|_| {
            gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("readback"),
                size: u64::from(padded_row(width)) * u64::from(height),
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        });
        // What a clear to the background leaves in the linear target: each sRGB value, to the
        // nearest of 255 steps.
        let [r, g, b] = background.map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8);
        Ok(Offscreen {
            gpu,
            renderer,
            drawn,
            readbacks,
            in_flight: std::collections::VecDeque::new(),
            next: 0,
            width,
            height,
            background: [r, g, b, 255],
            pixels: vec![0; (width * height * 4) as usize],
            times: DrawTimes::default(),
        })
    }

    /// The pixels `pose` can cover in this renderer's frame ([`FaceRenderer::pixel_bounds`]).
    pub fn pixel_bounds(&self, pose: &Pose) -> Option<PixelRect> {
        self.renderer.pixel_bounds(pose, (self.width, self.height))
    }

    /// Draws only `region` of each frame from now on, the rest of it background: the same
    /// pixels (but for the odd rounding of an edge) as long as the face stays inside it, with
    /// less for a software renderer to clear, resolve and read back. `None`: the whole frame.
    /// Frames drawn ahead and not yet read are dropped.
    pub fn draw_only(&mut self, region: Option<PixelRect>) -> Result<(), RenderError> {
        self.drop_in_flight()?;
        let size = (self.width, self.height);
        let region = region.map_or(PixelRect::whole(size), |r| r.within(size));
        if region != self.drawn.region {
            self.drawn = Drawn::new(&self.gpu.device, region, self.renderer.samples);
        }
        for pixel in self.pixels.chunks_exact_mut(4) {
            pixel.copy_from_slice(&self.background);
        }
        Ok(())
    }

    /// The part of the frame drawn ([`Offscreen::draw_only`]).
    pub fn drawn_region(&self) -> PixelRect {
        self.drawn.region
    }

    /// Where the time of the frames drawn so far went.
    pub fn times(&self) -> DrawTimes {
        self.times
    }

    /// Width and height in pixels.
    pub(crate) fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// The camera in use.
    pub fn camera(&self) -> Camera {
        self.renderer.camera()
    }

    /// Looks through another camera from the next frame on.
    pub fn set_camera(&mut self, camera: Camera) {
        self.renderer.set_camera(camera);
    }

    /// The view-projection matrix of the next frame.
    pub fn view_projection(&self) -> Mat4 {
        self.renderer
            .view_projection(self.width as f32 / self.height as f32)
    }

    /// Paints the face in per-vertex linear colours until called with `None`
    /// ([`FaceRenderer::set_colors`]).
    pub fn set_colors(&mut self, colors: Option<&[[f32; 3]]>) {
        self.renderer.set_colors(&self.gpu, colors);
    }

    /// Draws a pose and returns its pixels: RGBA8, sRGB, rows top to bottom. (A frame drawn
    /// ahead and not yet read is dropped.)
    pub fn render(&mut self, pose: &Pose) -> Result<&[u8], RenderError> {
        self.drop_in_flight()?;
        self.submit(pose)?;
        self.read_oldest()
    }

    /// Waits for the frames in flight and drops them unread.
    fn drop_in_flight(&mut self) -> Result<(), RenderError> {
        while let Some(frame) = self.in_flight.pop_front() {
            self.wait_for(&frame)?;
            self.readbacks[frame.buffer].unmap();
        }
        Ok(())
    }

    /// Draws `pose` (when given) and returns the pixels of the frame drawn before it, if any: so
    /// the GPU draws the next frame while the caller encodes this one. `render_ahead(None)`
    /// returns the last frame. Pixels as [`Offscreen::render`]'s.
    pub fn render_ahead(&mut self, pose: Option<&Pose>) -> Result<Option<&[u8]>, RenderError> {
        let drawing = usize::from(pose.is_some());
        if let Some(pose) = pose {
            self.submit(pose)?;
        }
        if self.in_flight.len() > drawing {
            self.read_oldest().map(Some)
        } else {
            Ok(None)
        }
    }

    /// Uploads `pose`, records its draw and the copy into the next read-back buffer, submits
    /// them and asks for the buffer to be mapped when they are done.
    fn submit(&mut self, pose: &Pose) -> Result<(), RenderError> {
        let started = Instant::now();
        let aspect = self.width as f32 / self.height as f32;
        self.renderer.update(&self.gpu, pose, aspect);
        let drawn = &self.drawn;
        let view = &drawn.resolved_view;
        let region = drawn.region;
        // The whole frame's viewport, shifted so that the region's corner is the targets'.
        let viewport = (region != PixelRect::whole((self.width, self.height))).then(|| {
            [
                -(region.x as f32),
                -(region.y as f32),
                self.width as f32,
                self.height as f32,
            ]
        });
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        let depth = &drawn.targets.depth;
        match &drawn.targets.msaa {
            Some(msaa) => self
                .renderer
                .encode(&mut encoder, msaa, Some(view), depth, viewport),
            None => self
                .renderer
                .encode(&mut encoder, view, None, depth, viewport),
        }
        let buffer = self.next;
        self.next = 1 - self.next;
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &drawn.resolved,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.readbacks[buffer],
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(drawn.padded_row),
                    rows_per_image: Some(region.height),
                },
            },
            wgpu::Extent3d {
                width: region.width,
                height: region.height,
                depth_or_array_layers: 1,
            },
        );
        let commands = encoder.finish();
        self.times.upload += started.elapsed();
        // On lavapipe a submission waits while the one before it is drawn: GPU time.
        let submitting = Instant::now();
        let submission = self.gpu.queue.submit([commands]);
        self.times.gpu += submitting.elapsed();
        let (sender, mapped) = std::sync::mpsc::channel();
        self.readbacks[buffer]
            .slice(..)
            .map_async(wgpu::MapMode::Read, move |result| {
                let _ = sender.send(result);
            });
        self.in_flight.push_back(InFlight {
            buffer,
            submission,
            mapped,
        });
        Ok(())
    }

    /// Waits until `frame` is drawn and its buffer mapped.
    fn wait_for(&self, frame: &InFlight) -> Result<(), RenderError> {
        let failed = |e: &dyn std::fmt::Display| RenderError::Readback(e.to_string());
        self.gpu
            .device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(frame.submission.clone()),
                timeout: None,
            })
            .map_err(|e| failed(&e))?;
        frame
            .mapped
            .recv()
            .map_err(|e| failed(&e))?
            .map_err(|e| failed(&e))
    }

    /// Waits for the oldest frame in flight and copies its pixels out.
    fn read_oldest(&mut self) -> Result<&[u8], RenderError> {
        let waiting = Instant::now();
        let frame = self
            .in_flight
            .pop_front()
            .ok_or_else(|| RenderError::Readback("no frame was drawn".to_owned()))?;
        self.wait_for(&frame)?;
        let drawn = Instant::now();
        let readback = &self.readbacks[frame.buffer];
        {
            let mapped = readback
                .slice(..)
                .get_mapped_range()
                .map_err(|e| RenderError::Readback(e.to_string()))?;
            let PixelRect {
                x,
                y,
                width,
                height,
            } = self.drawn.region;
            let frame_row = (self.width * 4) as usize;
            let (row, padded_row) = (width as usize * 4, self.drawn.padded_row as usize);
            let rows = self.pixels.chunks_exact_mut(frame_row);
            for (k, out) in rows.skip(y as usize).take(height as usize).enumerate() {
                let start = k * padded_row;
                out[x as usize * 4..][..row].copy_from_slice(&mapped[start..start + row]);
            }
        }
        readback.unmap();
        let times = &mut self.times;
        times.frames += 1;
        times.gpu += drawn - waiting;
        times.read_back += drawn.elapsed();
        Ok(&self.pixels)
    }
}

/// Refuses an image of `width`×`height` pixels over [`crate::limits::MAX_IMAGE_PIXELS`],
/// before anything is allocated for it.
pub fn check_image_size(what: &'static str, width: u64, height: u64) -> Result<(), RenderError> {
    if width.saturating_mul(height) > crate::limits::MAX_IMAGE_PIXELS {
        return Err(RenderError::TooLarge {
            what,
            width,
            height,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::PixelRect;

    fn rect(x: u32, y: u32, width: u32, height: u32) -> PixelRect {
        PixelRect {
            x,
            y,
            width,
            height,
        }
    }

    #[test]
    fn pixel_rects_join_and_stay_inside_the_frame() {
        assert_eq!(
            rect(10, 20, 5, 5).union(rect(2, 22, 4, 10)),
            rect(2, 20, 13, 12)
        );
        assert_eq!(rect(3, 4, 5, 6).union(rect(3, 4, 5, 6)), rect(3, 4, 5, 6));
        let far = rect(u32::MAX - 1, 0, 5, 1).union(rect(0, 0, 1, 1));
        assert_eq!(far, rect(0, 0, u32::MAX, 1), "no overflow");
        assert_eq!(rect(0, 0, 700, 20).within((640, 480)), rect(0, 0, 640, 20));
        assert_eq!(
            rect(600, 470, 100, 100).within((640, 480)),
            rect(600, 470, 40, 10)
        );
        // Nothing of it inside: one pixel at the nearest edge, so targets are never empty.
        assert_eq!(rect(900, 10, 5, 0).within((640, 480)), rect(639, 10, 1, 1));
    }

    /// The numbers of a `const NAME = vecN<f32>(…);` in the shader.
    fn shader_constant(name: &str) -> Vec<f64> {
        let source = include_str!("face.wgsl");
        let start = source
            .find(&format!("const {name} = vec"))
            .expect("in the shader");
        let inside = source[start..].split(['(', ')']).nth(1).unwrap_or_default();
        inside
            .split(',')
            .map(|n| n.trim().parse().expect("a number"))
            .collect()
    }

    #[test]
    fn the_shaders_srgb_curve_is_within_a_thousandth_of_an_8_bit_step() {
        let (n, d) = (
            shader_constant("SRGB_NUMERATOR"),
            shader_constant("SRGB_DENOMINATOR"),
        );
        assert_eq!((n.len(), d.len()), (4, 3));
        let fit = |c: f64| {
            let s = c.sqrt();
            (n[0] + s * (n[1] + s * (n[2] + s * n[3]))) / (1.0 + s * (d[0] + s * (d[1] + s * d[2])))
        };
        let worst = (0..=100_000)
            .map(|i| 0.0031308 + (1.0 - 0.0031308) * f64::from(i) / 100_000.0)
            .map(|c| (fit(c) - (1.055 * c.powf(1.0 / 2.4) - 0.055)).abs() * 255.0)
            .fold(0.0, f64::max);
        assert!(worst < 0.001, "off by {worst} of an 8-bit step");
    }
}
