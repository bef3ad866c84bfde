//! The headless host: the same egui UI and pipelines as the window, rendered into an
//! offscreen texture and read back (for `glass-ahrs render`, snapshot tests, benchmarks).

use super::{Display, cockpit_ui, install_fonts, register_pipelines};
use crate::render::offscreen::{self, Gpu, GpuError, Target};

/// A GPU device, an egui context and renderer, kept between frames.
pub struct Headless {
    gpu: Gpu,
    ctx: egui::Context,
    renderer: egui_wgpu::Renderer,
    target: Option<Target>,
    /// Whether egui has laid its fonts out already (the first frame needs two passes).
    warmed_up: bool,
}

impl Headless {
    /// Sets up the software (or any) adapter, egui with the cockpit fonts, and the pipelines.
    ///
    /// # Errors
    /// [`GpuError`] when no adapter or device can be had.
    pub fn new() -> Result<Self, GpuError> {
        let gpu = Gpu::new()?;
        let ctx = egui::Context::default();
        install_fonts(&ctx);
        ctx.set_visuals(egui::Visuals::dark());
        let mut renderer = egui_wgpu::Renderer::new(
            &gpu.device,
            offscreen::FORMAT,
            // The window's options (eframe with `dithering: false`), so that both hosts give
            // the same pixels; texture filtering by the adapter, as eframe does.
            egui_wgpu::RendererOptions {
                msaa_samples: 0,
                depth_stencil_format: None,
                dithering: false,
                predictable_texture_filtering: false,
            },
        );
        register_pipelines(&mut renderer, &gpu.device, offscreen::FORMAT);
        Ok(Self {
            gpu,
            ctx,
            renderer,
            target: None,
            warmed_up: false,
        })
    }

    /// The egui context (to style it like the window).
    #[must_use]
    pub fn context(&self) -> &egui::Context {
        &self.ctx
    }

    /// Runs the director's overlay shaders over the whole director instead of on their
    /// quads (see [`crate::render::Pipelines::set_whole_overlay`]): for tests.
    pub fn set_whole_overlay(&mut self, whole: bool) {
        if let Some(p) = self
            .renderer
            .callback_resources
            .get::<crate::render::Pipelines>()
        {
            p.set_whole_overlay(whole);
        }
    }

    /// The adapter frames are made on.
    #[must_use]
    pub fn adapter(&self) -> &str {
        &self.gpu.adapter
    }

    /// [`Headless::render_ui`], encoded as a PNG: the one way every command and test turns
    /// a headless frame into a picture.
    ///
    /// # Errors
    /// [`GpuError`] when the frame cannot be read back or encoded.
    pub fn render_png(
        &mut self,
        width: u32,
        height: u32,
        ui_fn: impl FnMut(&mut egui::Ui),
    ) -> Result<Vec<u8>, GpuError> {
        let rgba = self.render_ui(width, height, ui_fn)?;
        Ok(offscreen::encode_png(width, height, rgba)?)
    }

    /// Renders `ui` into a `width` × `height` frame at one pixel per point; RGBA rows.
    ///
    /// # Errors
    /// [`GpuError`] when the frame cannot be read back.
    pub fn render_ui(
        &mut self,
        width: u32,
        height: u32,
        mut ui_fn: impl FnMut(&mut egui::Ui),
    ) -> Result<&[u8], GpuError> {
        if self
            .target
            .as_ref()
            .is_none_or(|t| t.size() != (width, height))
        {
            self.target = Some(Target::new(&self.gpu.device, width, height));
        }
        let Some(target) = self.target.as_mut() else {
            return Err(GpuError::Readback("no target".to_owned()));
        };
        let input = || egui::RawInput {
            screen_rect: Some(egui::Rect::from_min_size(
                egui::Pos2::ZERO,
                egui::vec2(width as f32, height as f32),
            )),
            ..Default::default()
        };
        // On the first frame one pass lays the fonts out and a second draws; texture updates
        // of both are applied. Later frames take one pass.
        let mut output = None;
        let mut textures = egui::TexturesDelta::default();
        let passes = if self.warmed_up { 1 } else { 2 };
        self.warmed_up = true;
        // Each headless frame is a screen of its own: no G extremes carried over from the
        // frames before it (snapshots must not depend on what was drawn first).
        super::gmeter::forget(&self.ctx);
        for _ in 0..passes {
            let out = self.ctx.run_ui(input(), |ui| {
                egui::CentralPanel::default()
                    .frame(egui::Frame::NONE)
                    .show(ui, |ui| ui_fn(ui));
            });
            textures.append(out.textures_delta.clone());
            output = Some(out);
        }
        let Some(output) = output else {
            return Err(GpuError::Readback("egui made no frame".to_owned()));
        };
        let ppp = output.pixels_per_point;
        let jobs = self.ctx.tessellate(output.shapes, ppp);
        let (device, queue) = (&self.gpu.device, &self.gpu.queue);
        for (id, deltas) in &textures.set {
            for delta in deltas {
                self.renderer.update_texture(device, queue, *id, delta);
            }
        }
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [width, height],
            pixels_per_point: ppp,
        };
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("glass-ahrs frame"),
        });
        let mut commands =
            self.renderer
                .update_buffers(device, queue, &mut encoder, &jobs, &screen);
        {
            let pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("glass-ahrs frame"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &target.view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            let mut pass = pass.forget_lifetime();
            self.renderer.render(&mut pass, &jobs, &screen);
        }
        target.copy_out(&mut encoder);
        commands.push(encoder.finish());
        queue.submit(commands);
        for id in &textures.free {
            self.renderer.free_texture(id);
        }
        target.read(device)
    }

    /// Renders the cockpit screen for `d`.
    ///
    /// # Errors
    /// [`GpuError`] when the frame cannot be read back.
    pub fn render(&mut self, d: &Display, width: u32, height: u32) -> Result<&[u8], GpuError> {
        self.render_ui(width, height, |ui| cockpit_ui(ui, d))
    }
}
