//! egui drawn over a frame with egui-wgpu: the window's panel, and the same panel over headless frames.

use crate::error::ViewerError;

/// An egui context and its wgpu painter for one target format.
pub struct Overlay {
    /// The egui context (kept between frames).
    pub ctx: egui::Context,
    painter: egui_wgpu::Renderer,
    primed: bool,
}

impl Overlay {
    /// An overlay painting into targets of `format`.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        let painter = egui_wgpu::Renderer::new(
            device,
            format,
            egui_wgpu::RendererOptions { dithering: false, ..Default::default() },
        );
        let ctx = egui::Context::default();
        ctx.set_fonts(fonts());
        // No fade-ins: a panel is fully drawn on the frame it appears (headless frames are single shots).
        ctx.all_styles_mut(|s| s.animation_time = 0.0);
        Self { ctx, painter, primed: false }
    }

    /// Runs `ui` on `input` and paints the result over `target` (`size` pixels, `pixels_per_point` pixels a
    /// point), keeping what is there; returns what egui asks of the platform (cursor, clipboard).
    #[allow(clippy::too_many_arguments)]
    pub fn paint(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        target: &wgpu::TextureView,
        size: [u32; 2],
        pixels_per_point: f32,
        input: egui::RawInput,
        mut ui: impl FnMut(&egui::Context),
    ) -> Result<egui::PlatformOutput, ViewerError> {
        if !self.primed {
            // egui measures windows on their first pass and shows them from the second: run that pass first, so
            // that even a single headless frame has its panel.
            self.primed = true;
            let mut first = self.ctx.run_pass(input.clone(), |ctx| ui(ctx));
            self.upload_textures(device, queue, &mut first.textures_delta);
            self.free_textures(&mut first.textures_delta);
        }
        let mut output = self.ctx.run_pass(input, |ctx| ui(ctx));
        let jobs = self.ctx.tessellate(output.shapes, pixels_per_point);
        let screen = egui_wgpu::ScreenDescriptor { size_in_pixels: size, pixels_per_point };
        self.upload_textures(device, queue, &mut output.textures_delta);
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("egui") });
        let extra = self.painter.update_buffers(device, queue, &mut encoder, &jobs, &screen);
        {
            let pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("egui"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: target,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations { load: wgpu::LoadOp::Load, store: wgpu::StoreOp::Store },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            self.painter.render(&mut pass.forget_lifetime(), &jobs, &screen);
        }
        queue.submit(extra.into_iter().chain([encoder.finish()]));
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(ViewerError::Pipeline(e.to_string()));
        }
        self.free_textures(&mut output.textures_delta);
        Ok(output.platform_output)
    }

    fn upload_textures(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, delta: &mut egui::TexturesDelta) {
        for (id, deltas) in delta.set.drain() {
            for d in &deltas {
                self.painter.update_texture(device, queue, id, d);
            }
        }
    }

    fn free_textures(&mut self, delta: &mut egui::TexturesDelta) {
        for id in delta.free.drain() {
            self.painter.free_texture(&id);
        }
    }
}

/// egui's usual fonts (Ubuntu Light, Hack), from `epaint_default_fonts`: the registry here lacks the 0.38 release
/// of that crate which egui's own `default_fonts` feature needs, and the font files are the same.
fn fonts() -> egui::FontDefinitions {
    let mut defs = egui::FontDefinitions::empty();
    for (name, bytes) in
        [("Ubuntu-Light", epaint_default_fonts::UBUNTU_LIGHT), ("Hack", epaint_default_fonts::HACK_REGULAR)]
    {
        defs.font_data.insert(name.to_owned(), std::sync::Arc::new(egui::FontData::from_static(bytes)));
    }
    defs.families.insert(egui::FontFamily::Proportional, vec!["Ubuntu-Light".into(), "Hack".into()]);
    defs.families.insert(egui::FontFamily::Monospace, vec!["Hack".into(), "Ubuntu-Light".into()]);
    defs
}

/// Raw input for a frame of `width × height` pixels with no events (headless).
pub fn still_input(width: u32, height: u32) -> egui::RawInput {
    egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(width as f32, height as f32))),
        ..Default::default()
    }
}
