//! The device-once offscreen renderer.

use std::sync::mpsc;

use glam::{Mat3, Mat4, Vec3};
use wgpu::util::DeviceExt;

use crate::camera::Camera;
use crate::color::Color;
use crate::error::{RenderError, Result};
use crate::image::Image;
use crate::mesh::{INSTANCE, MeshData, MeshVertex};
use crate::overlay::Overlay;

/// Plain unorm holding sRGB-encoded values (the shaders encode; see `encode_srgb`).
const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Default MSAA sample count of every frame (see [`Renderer::with_samples`]): 1. Lines,
/// grid, dashes and markers are anti-aliased analytically in the shaders, so they are clean
/// without MSAA; only mesh silhouettes (vehicles, tanks) need 4× MSAA to be smooth.
pub const SAMPLE_COUNT: u32 = 1;

/// Size of the images a [`Renderer`] produces, in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RenderSize {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
}

impl RenderSize {
    /// A `width`×`height` size.
    pub const fn new(width: u32, height: u32) -> Self {
        Self { width, height }
    }

    /// 1280×720 (720p), the size the defaults are tuned for.
    pub const HD: Self = Self::new(1280, 720);

    /// width / height.
    pub fn aspect(&self) -> f32 {
        self.width as f32 / self.height.max(1) as f32
    }
}

/// The meshes in the shared mesh library.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum MeshKind {
    Plane = 0,
    Cube = 1,
    Cylinder = 2,
    Sphere = 3,
    Quadrotor = 4,
    CarBody = 5,
    Wheel = 6,
    DuctedFan = 7,
}
const MESH_KINDS: usize = 8;

/// Per-instance data of a mesh: model matrix, normal matrix, colour, params.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct MeshInstance {
    model: [[f32; 4]; 4],
    normal: [[f32; 4]; 3],
    color: [f32; 4],
    params: [f32; 4],
}

impl MeshInstance {
    /// Instance with world_from_model `m`, colour `color` and emissive fraction `emissive`.
    pub fn new(m: Mat4, color: Color, emissive: f32) -> Self {
        let n = Mat3::from_mat4(m).inverse().transpose();
        Self {
            model: m.to_cols_array_2d(),
            normal: [
                n.x_axis.extend(0.0).to_array(),
                n.y_axis.extend(0.0).to_array(),
                n.z_axis.extend(0.0).to_array(),
            ],
            color: color.to_array(),
            params: [emissive, 0.0, 0.0, 0.0],
        }
    }
}

/// One screen-space line segment.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct LineInstance {
    p0: [f32; 4],
    p1: [f32; 4],
    color: [f32; 4],
    style: [f32; 4],
}

#[cfg(test)]
impl LineInstance {
    /// Start point (m) and arc length there.
    pub fn p0(&self) -> [f32; 4] {
        self.p0
    }

    /// End point (m) and arc length there.
    pub fn p1(&self) -> [f32; 4] {
        self.p1
    }
}

impl LineInstance {
    /// Segment `a`→`b`, with arc lengths `sa`, `sb` (m) for dashes.
    pub fn new(
        a: Vec3,
        sa: f32,
        b: Vec3,
        sb: f32,
        color: Color,
        width_px: f32,
        dash: [f32; 2],
    ) -> Self {
        Self {
            p0: a.extend(sa).to_array(),
            p1: b.extend(sb).to_array(),
            color: color.to_array(),
            style: [width_px, dash[0], dash[1], 0.0],
        }
    }
}

/// One screen-space marker.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct MarkerInstance {
    pos: [f32; 4],
    color: [f32; 4],
    params: [f32; 4],
}

impl MarkerInstance {
    pub fn new(p: Vec3, size_px: f32, color: Color, shape: f32) -> Self {
        Self {
            pos: p.extend(size_px).to_array(),
            color: color.to_array(),
            params: [shape, 0.0, 0.0, 0.0],
        }
    }
}

#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Globals {
    view_proj: [[f32; 4]; 4],
    light: [f32; 4],
    viewport: [f32; 4],
}

/// A filled draw list with the camera and lighting it is drawn with.
#[derive(Debug)]
pub(crate) struct Frame {
    pub list: DrawList,
    pub camera: Camera,
    pub light_dir: Vec3,
    pub ambient: f32,
}

/// Everything one frame draws, in draw order. Kept in the renderer and cleared each frame
/// so its vectors keep their capacity.
#[derive(Debug, Default)]
pub(crate) struct DrawList {
    pub clear: Option<Color>,
    /// Drawn first, no depth test or write (ground).
    pub backdrop: Vec<(MeshKind, MeshInstance)>,
    /// Lines drawn over the backdrop and under everything else (grid).
    pub under_lines: Vec<LineInstance>,
    /// Opaque lit meshes (depth tested and written).
    pub opaque: Vec<(MeshKind, MeshInstance)>,
    /// Lines depth tested against the opaque meshes (paths).
    pub lines: Vec<LineInstance>,
    /// Alpha-blended meshes, depth tested, not written.
    pub translucent: Vec<(MeshKind, MeshInstance)>,
    /// Screen-space markers, always on top.
    pub markers: Vec<MarkerInstance>,
    /// Lines always on top (after the markers are not needed; drawn before them).
    pub overlay_lines: Vec<LineInstance>,
    /// Scratch screen positions (px) for path simplification (capacity kept).
    pub scratch_px: Vec<glam::Vec2>,
    /// Legend and labels, drawn on the CPU onto the read-back image.
    pub labels: Overlay,
}

impl DrawList {
    fn clear(&mut self) {
        self.clear = None;
        self.backdrop.clear();
        self.under_lines.clear();
        self.opaque.clear();
        self.lines.clear();
        self.translucent.clear();
        self.markers.clear();
        self.overlay_lines.clear();
        self.labels.clear();
    }
}

/// A GPU buffer that grows (doubling) but is never shrunk.
struct GrowBuffer {
    buf: wgpu::Buffer,
    capacity: u64,
    usage: wgpu::BufferUsages,
    label: &'static str,
}

impl GrowBuffer {
    fn new(device: &wgpu::Device, label: &'static str, usage: wgpu::BufferUsages) -> Self {
        let capacity = 64 * 1024;
        Self {
            buf: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: capacity,
                usage: usage | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            capacity,
            usage,
            label,
        }
    }

    /// Uploads `data`; returns true if the buffer had to be reallocated.
    fn write(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, data: &[u8]) -> bool {
        let need = data.len() as u64;
        let grown = need > self.capacity;
        if grown {
            self.capacity = need.next_power_of_two();
            self.buf = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size: self.capacity,
                usage: self.usage | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
        }
        if need > 0 {
            queue.write_buffer(&self.buf, 0, data);
        }
        grown
    }
}

struct Targets {
    size: RenderSize,
    samples: u32,
    msaa_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    resolve: wgpu::Texture,
    resolve_view: wgpu::TextureView,
    /// Read-back buffers: frame sequences alternate between them, so one frame is read
    /// back while the next renders ([`crate::FrameWriter`]); single frames use the first.
    staging: [wgpu::Buffer; 2],
    padded_row: u32,
}

impl Targets {
    fn new(device: &wgpu::Device, size: RenderSize, samples: u32) -> Self {
        let extent = wgpu::Extent3d {
            width: size.width,
            height: size.height,
            depth_or_array_layers: 1,
        };
        let tex = |label, samples, format, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: extent,
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let msaa = tex(
            "msaa colour",
            samples,
            COLOR_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let depth = tex(
            "msaa depth",
            samples,
            DEPTH_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let resolve = tex(
            "resolved colour",
            1,
            COLOR_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let padded_row = (size.width * 4).div_ceil(align) * align;
        let staging = [0, 1].map(|_| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("readback"),
                size: u64::from(padded_row) * u64::from(size.height),
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        });
        Self {
            size,
            samples,
            msaa_view: msaa.create_view(&Default::default()),
            depth_view: depth.create_view(&Default::default()),
            resolve_view: resolve.create_view(&Default::default()),
            resolve,
            staging,
            padded_row,
        }
    }
}

struct MeshRange {
    first_index: u32,
    index_count: u32,
    base_vertex: i32,
}

/// Offscreen renderer: device, pipelines, MSAA targets and buffers are created once in
/// [`Renderer::new`] and reused for every frame.
///
/// Each `render_*` call draws one scene into the internal target (1 sample by default,
/// 4× MSAA with [`Renderer::with_samples`], then resolved) and reads it back as an
/// [`Image`]. For many frames, reuse one `Renderer` and (optionally)
/// one `Image` with the `*_into` variants.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    adapter_info: wgpu::AdapterInfo,
    globals: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    storage_layout: wgpu::BindGroupLayout,
    storage_group: wgpu::BindGroup,
    mesh_backdrop: wgpu::RenderPipeline,
    mesh_ground: wgpu::RenderPipeline,
    mesh_opaque: wgpu::RenderPipeline,
    mesh_translucent: wgpu::RenderPipeline,
    line: wgpu::RenderPipeline,
    line_overlay: wgpu::RenderPipeline,
    marker: wgpu::RenderPipeline,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    meshes: Vec<MeshRange>,
    mesh_instances: GrowBuffer,
    line_instances: GrowBuffer,
    marker_instances: GrowBuffer,
    targets: Targets,
    pub(crate) list: DrawList,
    mesh_scratch: Vec<MeshInstance>,
    line_scratch: Vec<LineInstance>,
}

impl std::fmt::Debug for Renderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Renderer")
            .field("adapter", &self.adapter_info.name)
            .field("backend", &self.adapter_info.backend)
            .field("size", &self.targets.size)
            .finish_non_exhaustive()
    }
}

impl Renderer {
    /// Creates the device, pipelines and targets for images of `size`.
    ///
    /// The instance honours `WGPU_BACKEND` (e.g. `WGPU_BACKEND=gl`). Returns
    /// [`RenderError::NoAdapter`] when no adapter exists (then install
    /// `mesa-vulkan-drivers` and `libvulkan1`, or set `WGPU_BACKEND=gl`).
    pub fn new(size: RenderSize) -> Result<Self> {
        Self::with_samples(size, SAMPLE_COUNT)
    }

    /// Like [`Renderer::new`] with another MSAA sample count: 1 (default; lines and
    /// markers still anti-aliased in the shaders) or 4 (also smooth mesh silhouettes,
    /// about 3-4× slower per frame on CPU rasterisers such as lavapipe).
    pub fn with_samples(size: RenderSize, samples: u32) -> Result<Self> {
        let samples = if samples >= 4 { 4 } else { 1 };
        pollster::block_on(Self::new_async(size, samples))
    }

    async fn new_async(size: RenderSize, samples: u32) -> Result<Self> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle().with_env());
        let adapter = instance
            .request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                ..Default::default()
            })
            .await
            .map_err(|e| RenderError::NoAdapter {
                reason: e.to_string(),
            })?;
        let adapter_info = adapter.get_info();
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("flatbed-render"),
                required_limits: adapter.limits(),
                ..Default::default()
            })
            .await
            .map_err(|e| RenderError::Device(e.to_string()))?;
        let max = device.limits().max_texture_dimension_2d;
        check_size(size, max)?;

        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("flatbed-render shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
        });
        let bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("globals"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let storage_entry = |binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::VERTEX,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: true },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let storage_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("lines and markers"),
            entries: &[storage_entry(0), storage_entry(1)],
        });
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("globals"),
            layout: &bgl,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: globals.as_entire_binding(),
            }],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("flatbed-render"),
            bind_group_layouts: &[Some(&bgl), Some(&storage_layout)],
            immediate_size: 0,
        });

        let mesh_attrs = wgpu::vertex_attr_array![
            0 => Float32x3, 1 => Float32x3, 2 => Float32x3, 3 => Float32
        ];
        let mesh_inst_attrs = wgpu::vertex_attr_array![
            4 => Float32x4, 5 => Float32x4, 6 => Float32x4, 7 => Float32x4,
            8 => Float32x4, 9 => Float32x4, 10 => Float32x4,
            11 => Float32x4, 12 => Float32x4
        ];
        let mesh_buffers = [
            Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<MeshVertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &mesh_attrs,
            }),
            Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<MeshInstance>() as u64,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &mesh_inst_attrs,
            }),
        ];
        let line_buffers: [Option<wgpu::VertexBufferLayout<'_>>; 0] = [];
        let marker_buffers: [Option<wgpu::VertexBufferLayout<'_>>; 0] = [];

        struct P<'a> {
            label: &'a str,
            vs: &'a str,
            fs: &'a str,
            buffers: &'a [Option<wgpu::VertexBufferLayout<'a>>],
            cull: Option<wgpu::Face>,
            depth_write: bool,
            depth_compare: wgpu::CompareFunction,
            blend: bool,
        }
        let make = |p: P<'_>| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(p.label),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some(p.vs),
                    compilation_options: Default::default(),
                    buffers: p.buffers,
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    cull_mode: p.cull,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(p.depth_write),
                    depth_compare: Some(p.depth_compare),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState {
                    count: samples,
                    ..Default::default()
                },
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some(p.fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: COLOR_FORMAT,
                        blend: p.blend.then_some(wgpu::BlendState::ALPHA_BLENDING),
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        use wgpu::CompareFunction as C;
        let mesh_backdrop = make(P {
            label: "mesh backdrop",
            vs: "vs_mesh",
            fs: "fs_mesh",
            buffers: &mesh_buffers,
            cull: None,
            depth_write: false,
            depth_compare: C::Always,
            blend: true,
        });
        // The ground plane: opaque, unlit (emissive), no blending - it covers most of the
        // picture, and blending into an sRGB target is costly on CPU rasterisers.
        let mesh_ground = make(P {
            label: "mesh ground",
            vs: "vs_flat",
            fs: "fs_flat",
            buffers: &mesh_buffers,
            cull: None,
            depth_write: false,
            depth_compare: C::Always,
            blend: false,
        });
        let mesh_opaque = make(P {
            label: "mesh opaque",
            vs: "vs_mesh",
            fs: "fs_mesh",
            buffers: &mesh_buffers,
            cull: Some(wgpu::Face::Back),
            depth_write: true,
            depth_compare: C::Less,
            blend: false,
        });
        let mesh_translucent = make(P {
            label: "mesh translucent",
            vs: "vs_mesh",
            fs: "fs_mesh",
            buffers: &mesh_buffers,
            cull: None,
            depth_write: false,
            depth_compare: C::LessEqual,
            blend: true,
        });
        let line = make(P {
            label: "lines",
            vs: "vs_line",
            fs: "fs_line",
            buffers: &line_buffers,
            cull: None,
            depth_write: false,
            depth_compare: C::LessEqual,
            blend: true,
        });
        let line_overlay = make(P {
            label: "overlay lines",
            vs: "vs_line",
            fs: "fs_line",
            buffers: &line_buffers,
            cull: None,
            depth_write: false,
            depth_compare: C::Always,
            blend: true,
        });
        let marker = make(P {
            label: "markers",
            vs: "vs_marker",
            fs: "fs_marker",
            buffers: &marker_buffers,
            cull: None,
            depth_write: false,
            depth_compare: C::Always,
            blend: true,
        });

        // Mesh library, uploaded once.
        let mut all = MeshData::default();
        let mut meshes = Vec::with_capacity(MESH_KINDS);
        for kind in [
            MeshKind::Plane,
            MeshKind::Cube,
            MeshKind::Cylinder,
            MeshKind::Sphere,
            MeshKind::Quadrotor,
            MeshKind::CarBody,
            MeshKind::Wheel,
            MeshKind::DuctedFan,
        ] {
            let m = match kind {
                MeshKind::Plane => MeshData::plane(INSTANCE),
                MeshKind::Cube => MeshData::cube(INSTANCE),
                MeshKind::Cylinder => MeshData::cylinder(48, INSTANCE),
                MeshKind::Sphere => MeshData::sphere(12, 24, INSTANCE),
                MeshKind::Quadrotor => MeshData::quadrotor(),
                MeshKind::CarBody => MeshData::car_body(),
                MeshKind::Wheel => MeshData::wheel(),
                MeshKind::DuctedFan => MeshData::ducted_fan(),
            };
            debug_assert_eq!(kind as usize, meshes.len());
            meshes.push(MeshRange {
                first_index: all.indices.len() as u32,
                index_count: m.indices.len() as u32,
                base_vertex: all.vertices.len() as i32,
            });
            all.vertices.extend_from_slice(&m.vertices);
            all.indices.extend_from_slice(&m.indices);
        }
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("mesh vertices"),
            contents: bytemuck::cast_slice(&all.vertices),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let indices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("mesh indices"),
            contents: bytemuck::cast_slice(&all.indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        let v = wgpu::BufferUsages::VERTEX;
        let st = wgpu::BufferUsages::STORAGE;
        let line_instances = GrowBuffer::new(&device, "line segments", st);
        let marker_instances = GrowBuffer::new(&device, "markers", st);
        let storage_group =
            make_storage_group(&device, &storage_layout, &line_instances, &marker_instances);
        Ok(Self {
            mesh_instances: GrowBuffer::new(&device, "mesh instances", v),
            line_instances,
            marker_instances,
            storage_layout,
            storage_group,
            targets: Targets::new(&device, size, samples),
            device,
            queue,
            adapter_info,
            globals,
            bind_group,
            mesh_backdrop,
            mesh_ground,
            mesh_opaque,
            mesh_translucent,
            line,
            line_overlay,
            marker,
            vertices,
            indices,
            meshes,
            list: DrawList::default(),
            mesh_scratch: Vec::new(),
            line_scratch: Vec::new(),
        })
    }

    /// Size of the images this renderer produces.
    pub fn size(&self) -> RenderSize {
        self.targets.size
    }

    /// Human-readable adapter description, e.g. `llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan)`.
    pub fn adapter_name(&self) -> String {
        format!(
            "{} ({:?})",
            self.adapter_info.name, self.adapter_info.backend
        )
    }

    /// Changes the image size, recreating only the render targets (pipelines are kept).
    pub fn resize(&mut self, size: RenderSize) -> Result<()> {
        if size != self.targets.size {
            check_size(size, self.device.limits().max_texture_dimension_2d)?;
            self.targets = Targets::new(&self.device, size, self.targets.samples);
        }
        Ok(())
    }

    /// Takes the draw list out for filling (cleared, capacity kept).
    pub(crate) fn take_list(&mut self) -> DrawList {
        let mut l = std::mem::take(&mut self.list);
        l.clear();
        l
    }

    /// Draws `frame` into the internal target, copies it into the first read-back buffer
    /// and waits for the GPU; its labels stay for [`Renderer::read_into`].
    pub(crate) fn draw_frame(&mut self, frame: Frame) -> Result<()> {
        let submission = self.submit_frame(frame, 0)?;
        self.wait(submission)
    }

    /// Blocks until `submission` has executed.
    pub(crate) fn wait(&self, submission: wgpu::SubmissionIndex) -> Result<()> {
        self.device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(submission),
                timeout: None,
            })
            .map(|_| ())
            .map_err(|e| RenderError::Readback(e.to_string()))
    }

    /// Records `frame`, a copy of the result into read-back buffer `slot` (0 or 1), and
    /// submits both without waiting. The draw list (with its labels) is kept for reuse.
    pub(crate) fn submit_frame(
        &mut self,
        frame: Frame,
        slot: usize,
    ) -> Result<wgpu::SubmissionIndex> {
        let Frame {
            list,
            camera,
            light_dir,
            ambient,
        } = frame;
        let size = self.targets.size;
        let globals = Globals {
            view_proj: camera.view_proj(size.aspect()).to_cols_array_2d(),
            light: light_dir.normalize_or(Vec3::Z).extend(ambient).to_array(),
            viewport: [size.width as f32, size.height as f32, 0.0, 0.0],
        };
        self.queue
            .write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));

        // Mesh instances: backdrop, opaque, translucent; each sorted by mesh kind.
        let mut passes = [list.backdrop, list.opaque, list.translucent];
        self.mesh_scratch.clear();
        let mut mesh_draws: [Vec<(MeshKind, u32, u32)>; 3] = Default::default();
        for (pass, draws) in passes.iter_mut().zip(mesh_draws.iter_mut()) {
            pass.sort_by_key(|(k, _)| *k);
            for (kind, inst) in pass.iter() {
                let i = self.mesh_scratch.len() as u32;
                self.mesh_scratch.push(*inst);
                match draws.last_mut() {
                    Some((k, _, end)) if k == kind => *end = i + 1,
                    _ => draws.push((*kind, i, i + 1)),
                }
            }
        }
        self.mesh_instances.write(
            &self.device,
            &self.queue,
            bytemuck::cast_slice(&self.mesh_scratch),
        );
        self.line_scratch.clear();
        self.line_scratch.extend_from_slice(&list.under_lines);
        self.line_scratch.extend_from_slice(&list.lines);
        self.line_scratch.extend_from_slice(&list.overlay_lines);
        let n_under = list.under_lines.len() as u32;
        let n_lines = list.lines.len() as u32;
        let n_overlay = list.overlay_lines.len() as u32;
        let grown_lines = self.line_instances.write(
            &self.device,
            &self.queue,
            bytemuck::cast_slice(&self.line_scratch),
        );
        let grown_markers = self.marker_instances.write(
            &self.device,
            &self.queue,
            bytemuck::cast_slice(&list.markers),
        );
        if grown_lines || grown_markers {
            self.storage_group = make_storage_group(
                &self.device,
                &self.storage_layout,
                &self.line_instances,
                &self.marker_instances,
            );
        }
        let n_markers = list.markers.len() as u32;
        // The target holds sRGB-encoded values (see COLOR_FORMAT).
        let clear = list.clear.unwrap_or(Color::WHITE).to_srgba8();
        let clear = clear.map(|c| f64::from(c) / 255.0);

        let multisampled = self.targets.samples > 1;
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("frame"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: if multisampled {
                        &self.targets.msaa_view
                    } else {
                        &self.targets.resolve_view
                    },
                    depth_slice: None,
                    resolve_target: multisampled.then_some(&self.targets.resolve_view),
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: clear[0],
                            g: clear[1],
                            b: clear[2],
                            a: 1.0,
                        }),
                        store: if multisampled {
                            wgpu::StoreOp::Discard
                        } else {
                            wgpu::StoreOp::Store
                        },
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.targets.depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &self.bind_group, &[]);
            pass.set_bind_group(1, &self.storage_group, &[]);
            let mesh_pass = |pass: &mut wgpu::RenderPass<'_>,
                             pipeline: &wgpu::RenderPipeline,
                             draws: &[(MeshKind, u32, u32)]| {
                if draws.is_empty() {
                    return;
                }
                pass.set_pipeline(pipeline);
                pass.set_vertex_buffer(0, self.vertices.slice(..));
                pass.set_vertex_buffer(1, self.mesh_instances.buf.slice(..));
                pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
                for &(kind, a, b) in draws {
                    let r = &self.meshes[kind as usize];
                    pass.draw_indexed(
                        r.first_index..r.first_index + r.index_count,
                        r.base_vertex,
                        a..b,
                    );
                }
            };
            let line_pass = |pass: &mut wgpu::RenderPass<'_>,
                             pipeline: &wgpu::RenderPipeline,
                             a: u32,
                             b: u32| {
                if a == b {
                    return;
                }
                pass.set_pipeline(pipeline);
                pass.draw(6 * a..6 * b, 0..1);
            };
            // Backdrop: opaque ground planes first (sorted by kind), then blended meshes.
            let n_ground = mesh_draws[0]
                .iter()
                .take_while(|(k, _, _)| *k == MeshKind::Plane)
                .count();
            mesh_pass(&mut pass, &self.mesh_ground, &mesh_draws[0][..n_ground]);
            mesh_pass(&mut pass, &self.mesh_backdrop, &mesh_draws[0][n_ground..]);
            line_pass(&mut pass, &self.line, 0, n_under);
            mesh_pass(&mut pass, &self.mesh_opaque, &mesh_draws[1]);
            line_pass(&mut pass, &self.line, n_under, n_under + n_lines);
            mesh_pass(&mut pass, &self.mesh_translucent, &mesh_draws[2]);
            line_pass(
                &mut pass,
                &self.line_overlay,
                n_under + n_lines,
                n_under + n_lines + n_overlay,
            );
            if n_markers > 0 {
                pass.set_pipeline(&self.marker);
                pass.draw(0..6 * n_markers, 0..1);
            }
        }
        let [backdrop, opaque, translucent] = passes;
        self.list = DrawList {
            backdrop,
            opaque,
            translucent,
            ..list
        };
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &self.targets.resolve,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.targets.staging[slot],
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.targets.padded_row),
                    rows_per_image: Some(size.height),
                },
            },
            wgpu::Extent3d {
                width: size.width,
                height: size.height,
                depth_or_array_layers: 1,
            },
        );
        Ok(self.queue.submit([enc.finish()]))
    }

    /// Copies the last drawn frame into `image` (resized as needed, allocation reused) and
    /// draws its legend and labels onto it.
    pub fn read_into(&mut self, image: &mut Image) -> Result<()> {
        self.copy_out(0, None, image)?;
        self.list.labels.apply(image);
        Ok(())
    }

    /// Maps read-back buffer `slot` once the GPU has written it (after `submission`, or
    /// after everything submitted if `None`) and copies it into `image` (rows unpadded).
    pub(crate) fn copy_out(
        &self,
        slot: usize,
        submission: Option<wgpu::SubmissionIndex>,
        image: &mut Image,
    ) -> Result<()> {
        let t = &self.targets;
        let buffer = &t.staging[slot];
        let slice = buffer.slice(..);
        let (tx, rx) = mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::Wait {
                submission_index: submission,
                timeout: None,
            })
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        rx.recv()
            .map_err(|e| RenderError::Readback(e.to_string()))?
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        let (w, h) = (t.size.width as usize, t.size.height as usize);
        image.width = t.size.width;
        image.height = t.size.height;
        image.rgba.clear();
        image.rgba.reserve(w * h * 4);
        {
            let data = slice
                .get_mapped_range()
                .map_err(|e| RenderError::Readback(e.to_string()))?;
            if t.padded_row as usize == w * 4 {
                image.rgba.extend_from_slice(&data[..w * h * 4]);
            } else {
                for row in data.chunks_exact(t.padded_row as usize).take(h) {
                    image.rgba.extend_from_slice(&row[..w * 4]);
                }
            }
        }
        buffer.unmap();
        Ok(())
    }
}

fn make_storage_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    lines: &GrowBuffer,
    markers: &GrowBuffer,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("lines and markers"),
        layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: lines.buf.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: markers.buf.as_entire_binding(),
            },
        ],
    })
}

fn check_size(size: RenderSize, max: u32) -> Result<()> {
    if size.width == 0 || size.height == 0 || size.width > max || size.height > max {
        return Err(RenderError::InvalidSize {
            width: size.width,
            height: size.height,
            max,
        });
    }
    Ok(())
}
