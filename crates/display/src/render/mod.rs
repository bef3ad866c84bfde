//! wgpu only: the attitude-director and heading-tape pipelines, their uniforms, and an
//! offscreen target with readback. Knows a [`Frame`] of attitude and flags, nothing else:
//! no egui, no fusion, no recordings.
//!
//! See [`Pipelines::prepare`] (per frame: one buffer write per pipeline) and
//! [`Pipelines::paint_attitude`] / [`Pipelines::paint_heading`] (one draw each).

pub mod offscreen;
pub mod pieces;

use bytemuck::{Pod, Zeroable};
use glam::{EulerRot, Mat3};

/// What the display shows, in plain numbers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// Heading, rad.
    pub yaw_rad: f32,
    /// Pitch, rad.
    pub pitch_rad: f32,
    /// Roll, rad (positive right wing down).
    pub roll_rad: f32,
    /// Lateral specific force over g (slip/skid ball), when an accelerometer is there.
    pub slip: Option<f32>,
    /// No trustworthy attitude: the horizon is replaced by a red cross.
    pub failed: bool,
    /// Display brightness: 1 by day, less at night.
    pub brightness: f32,
}

impl Frame {
    /// Wings level, heading north, valid, full brightness.
    #[must_use]
    pub fn level() -> Self {
        Self {
            yaw_rad: 0.0,
            pitch_rad: 0.0,
            roll_rad: 0.0,
            slip: None,
            failed: false,
            brightness: 1.0,
        }
    }

    /// `nav_from_body` for the attitude (3-2-1 Euler).
    #[must_use]
    pub fn nav_from_body(&self) -> Mat3 {
        Mat3::from_euler(EulerRot::ZYX, self.yaw_rad, self.pitch_rad, self.roll_rad)
    }
}

/// Pixels per degree of pitch for a director `height_px` tall: ±24° from edge to edge.
#[must_use]
pub fn pixels_per_degree(height_px: f32) -> f32 {
    height_px / 48.0
}

/// Degrees of heading across the tape.
pub const TAPE_SPAN_DEG: f32 = 60.0;

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct AttitudeUniforms {
    rect: [f32; 4],
    c0: [f32; 4],
    c1: [f32; 4],
    c2: [f32; 4],
    params: [f32; 4],
    across: [f32; 4],
    pointer_tip_left: [f32; 4],
    pointer_right_slip: [f32; 4],
    roll_cs: [f32; 4],
}

/// `v` turned by `angle` (rad, counter-clockwise on a y-down screen is negative).
fn rot(v: glam::Vec2, angle: f32) -> glam::Vec2 {
    glam::Vec2::from_angle(angle).rotate(v)
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct HeadingUniforms {
    rect: [f32; 4],
    params: [f32; 4],
}

/// From the last [`Pipelines::prepare`]: how many overlay vertices each pipeline draws, and
/// whether the frame is ATT FAIL.
#[derive(Clone, Copy, Debug, Default)]
struct Drawn {
    counts: [u32; 4],
    failed: bool,
}

/// The pipelines and their uniform buffers, built once.
pub struct Pipelines {
    attitude: wgpu::RenderPipeline,
    attitude_fail: wgpu::RenderPipeline,
    /// Ladder, roll scale, bank pointer and slip bar, aircraft symbol: one pipeline each,
    /// each drawn only on its quads of [`pieces`].
    overlay: [wgpu::RenderPipeline; 4],
    overlay_vertices: wgpu::Buffer,
    drawn: std::sync::Mutex<Drawn>,
    /// Draw the overlay shaders over the whole director instead of on their quads (slow;
    /// the reference the quads are tested against).
    whole: std::sync::atomic::AtomicBool,
    heading: wgpu::RenderPipeline,
    heading_fail: wgpu::RenderPipeline,
    attitude_uniforms: wgpu::Buffer,
    heading_uniforms: wgpu::Buffer,
    attitude_bind: wgpu::BindGroup,
    heading_bind: wgpu::BindGroup,
}

fn pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    format: wgpu::TextureFormat,
    (label, fragment, blend): (&str, &str, Option<wgpu::BlendState>),
) -> wgpu::RenderPipeline {
    pipeline_with(
        device,
        module,
        layout,
        format,
        (label, "vs_main", fragment, blend),
    )
}

fn pipeline_with(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    format: wgpu::TextureFormat,
    (label, vertex, fragment, blend): (&str, &str, &str, Option<wgpu::BlendState>),
) -> wgpu::RenderPipeline {
    let srgb = [("SRGB_TARGET", if format.is_srgb() { 1.0 } else { 0.0 })];
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some(vertex),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            buffers: if vertex == "vs_quads" {
                &QUAD_VERTEX
            } else {
                &[]
            },
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(fragment),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &srgb,
                ..Default::default()
            },
            targets: &[Some(wgpu::ColorTargetState {
                format,
                blend,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// `vs_quads`' one attribute: a vertex in pixels from the director's centre.
const QUAD_VERTEX: [Option<wgpu::VertexBufferLayout<'static>>; 1] =
    [Some(wgpu::VertexBufferLayout {
        array_stride: 8,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &wgpu::vertex_attr_array![0 => Float32x2],
    })];

fn uniform_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("glass-ahrs uniforms"),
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
    })
}

impl Pipelines {
    /// Builds both pipelines for a colour target of `format`.
    #[must_use]
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        let layout = uniform_layout(device);
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("glass-ahrs"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let attitude_module =
            device.create_shader_module(wgpu::include_wgsl!("../../../../shaders/attitude.wgsl"));
        let heading_module =
            device.create_shader_module(wgpu::include_wgsl!("../../../../shaders/heading.wgsl"));
        let buffer = |label, size: usize| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let attitude_uniforms = buffer("attitude uniforms", size_of::<AttitudeUniforms>());
        let heading_uniforms = buffer("heading uniforms", size_of::<HeadingUniforms>());
        let bind = |buf: &wgpu::Buffer| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("glass-ahrs uniforms"),
                layout: &layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: buf.as_entire_binding(),
                }],
            })
        };
        Self {
            attitude: pipeline(
                device,
                &attitude_module,
                &pipeline_layout,
                format,
                ("attitude", "fs_main", None),
            ),
            attitude_fail: pipeline(
                device,
                &attitude_module,
                &pipeline_layout,
                format,
                ("attitude fail", "fs_fail", None),
            ),
            overlay: ["fs_ladder", "fs_scale", "fs_pointer", "fs_symbol"].map(|entry| {
                pipeline_with(
                    device,
                    &attitude_module,
                    &pipeline_layout,
                    format,
                    (
                        entry,
                        "vs_quads",
                        entry,
                        Some(wgpu::BlendState::PREMULTIPLIED_ALPHA_BLENDING),
                    ),
                )
            }),
            overlay_vertices: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("overlay quads"),
                size: (pieces::MAX_VERTICES * 8) as u64,
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            drawn: std::sync::Mutex::new(Drawn::default()),
            whole: std::sync::atomic::AtomicBool::new(false),
            heading: pipeline(
                device,
                &heading_module,
                &pipeline_layout,
                format,
                ("heading", "fs_main", None),
            ),
            heading_fail: pipeline(
                device,
                &heading_module,
                &pipeline_layout,
                format,
                ("heading fail", "fs_fail", None),
            ),
            attitude_bind: bind(&attitude_uniforms),
            heading_bind: bind(&heading_uniforms),
            attitude_uniforms,
            heading_uniforms,
        }
    }

    /// Writes this frame's uniforms: the director in `adi_px` and the tape in `tape_px`
    /// (`[x, y, width, height]` in framebuffer pixels).
    pub fn prepare(&self, queue: &wgpu::Queue, frame: &Frame, adi_px: [f32; 4], tape_px: [f32; 4]) {
        let c = frame.nav_from_body();
        let col = |v: glam::Vec3| [v.x, v.y, v.z, 0.0];
        // The shader's geometry that does not depend on the pixel.
        let m = adi_px[2].min(adi_px[3]);
        let r = 0.40 * m;
        let roll = frame.roll_rad;
        let tip = rot(glam::Vec2::new(0.0, -r + 2.0), -roll);
        let left = rot(glam::Vec2::new(-0.028 * m, -r + 0.045 * m), -roll);
        let right = rot(glam::Vec2::new(0.028 * m, -r + 0.045 * m), -roll);
        let slip = frame.slip.unwrap_or(0.0).clamp(-1.0, 1.0) * 0.05 * m;
        let slip_centre = rot(glam::Vec2::new(slip, -r + 0.065 * m), -roll);
        let (sy, cy) = frame.yaw_rad.sin_cos();
        // The bank pointer's and slip bar's box, then every overlay piece.
        let corners = [
            tip,
            left,
            right,
            slip_centre - glam::Vec2::splat(0.035 * m),
            slip_centre + glam::Vec2::splat(0.035 * m),
        ];
        let (lo, hi) = corners.iter().fold(
            (glam::Vec2::splat(f32::MAX), glam::Vec2::splat(f32::MIN)),
            |(lo, hi), v| (lo.min(*v), hi.max(*v)),
        );
        let pointer = [lo.x - 4.0, lo.y - 4.0, hi.x + 4.0, hi.y + 4.0];
        let size = glam::Vec2::new(adi_px[2], adi_px[3]);
        let p = if self.whole.load(std::sync::atomic::Ordering::Relaxed) {
            pieces::whole(size)
        } else {
            pieces::pieces(
                c,
                frame.yaw_rad,
                pixels_per_degree(adi_px[3]),
                size,
                pointer,
            )
        };
        queue.write_buffer(&self.overlay_vertices, 0, bytemuck::cast_slice(&p.vertices));
        if let Ok(mut d) = self.drawn.lock() {
            *d = Drawn {
                counts: p.counts,
                failed: frame.failed,
            };
        }
        let a = AttitudeUniforms {
            rect: adi_px,
            c0: col(c.x_axis),
            c1: col(c.y_axis),
            c2: col(c.z_axis),
            params: [
                pixels_per_degree(adi_px[3]),
                if frame.slip.is_some() { 1.0 } else { 0.0 },
                frame.brightness,
                0.0,
            ],
            across: [-sy, cy, 0.0, 0.0],
            pointer_tip_left: [tip.x, tip.y, left.x, left.y],
            pointer_right_slip: [right.x, right.y, slip_centre.x, slip_centre.y],
            roll_cs: [roll.cos(), roll.sin(), 0.0, 0.0],
        };
        queue.write_buffer(&self.attitude_uniforms, 0, bytemuck::bytes_of(&a));
        let h = HeadingUniforms {
            rect: tape_px,
            params: [
                frame.yaw_rad.to_degrees(),
                TAPE_SPAN_DEG,
                frame.brightness,
                0.0,
            ],
        };
        queue.write_buffer(&self.heading_uniforms, 0, bytemuck::bytes_of(&h));
    }

    /// Runs the ladder and mark shaders over the whole director from the next
    /// [`Pipelines::prepare`] on, when `whole`: the slow reference that shows the quads of
    /// [`pieces`] leave every pixel as it would be.
    pub fn set_whole_overlay(&self, whole: bool) {
        self.whole
            .store(whole, std::sync::atomic::Ordering::Relaxed);
    }

    /// Draws the attitude director into the pass's current viewport: the world over all of
    /// it, then the ladder and the fixed marks on their quads.
    pub fn paint_attitude(&self, pass: &mut wgpu::RenderPass<'_>) {
        let d = self.drawn.lock().map(|d| *d).unwrap_or_default();
        pass.set_pipeline(if d.failed {
            &self.attitude_fail
        } else {
            &self.attitude
        });
        pass.set_bind_group(0, &self.attitude_bind, &[]);
        pass.draw(0..3, 0..1);
        if d.failed {
            return;
        }
        pass.set_vertex_buffer(0, self.overlay_vertices.slice(..));
        let mut first = 0;
        for (pipeline, n) in self.overlay.iter().zip(d.counts) {
            if n > 0 {
                pass.set_pipeline(pipeline);
                pass.set_bind_group(0, &self.attitude_bind, &[]);
                pass.draw(first..first + n, 0..1);
            }
            first += n;
        }
    }

    /// Draws the heading tape into the pass's current viewport.
    pub fn paint_heading(&self, pass: &mut wgpu::RenderPass<'_>) {
        let failed = self.drawn.lock().is_ok_and(|d| d.failed);
        pass.set_pipeline(if failed {
            &self.heading_fail
        } else {
            &self.heading
        });
        pass.set_bind_group(0, &self.heading_bind, &[]);
        pass.draw(0..3, 0..1);
    }
}
