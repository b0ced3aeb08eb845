//! The demo's egui panel: terrain size, roughness and seed, morphology operation and structuring element,
//! watershed colouring, render mode, shading model, transparency, spin, and the frame rate.

use scenegraph::{PolygonMode, ShadeModel};
use terrain::morphology::{MorphOp, StructuringElement};

use crate::demo::DemoParams;

/// What the panel reports besides the parameters.
#[derive(Clone, Debug, Default)]
pub struct PanelStatus {
    /// Frames per second, averaged over the last second.
    pub fps: f32,
    /// Triangles of the last frame.
    pub triangles: usize,
    /// Draw calls of the last frame.
    pub draw_calls: usize,
    /// Where frames are being recorded, if they are.
    pub recording: Option<String>,
    /// The last message (a screenshot written, an error).
    pub message: String,
}

const OPS: [(MorphOp, &str); 7] = [
    (MorphOp::Erosion, "erosion"),
    (MorphOp::Dilation, "dilation"),
    (MorphOp::Opening, "opening"),
    (MorphOp::Closing, "closing"),
    (MorphOp::WhiteTopHat, "white top-hat"),
    (MorphOp::BlackTopHat, "black top-hat"),
    (MorphOp::Gradient, "gradient"),
];

/// Draws the panel, editing `params` in place.
pub fn demo_panel(ctx: &egui::Context, params: &mut DemoParams, status: &PanelStatus) {
    egui::Window::new("Terrain").default_pos([12.0, 12.0]).resizable(false).show(ctx, |ui| {
        let fps = if status.fps > 0.0 { format!("{:.1} fps · ", status.fps) } else { String::new() };
        ui.label(format!("{fps}{} triangles · {} draws", status.triangles, status.draw_calls));
        ui.separator();
        let side = 1u32 << params.iterations;
        ui.add(egui::Slider::new(&mut params.iterations, 4..=11).text(format!("size ({}²)", side + 1)));
        ui.add(egui::Slider::new(&mut params.roughness, 0.1..=0.95).text("roughness"));
        ui.horizontal(|ui| {
            ui.add(egui::DragValue::new(&mut params.seed));
            ui.label("seed");
        });
        ui.separator();
        let name = params.morphology.map_or("none", |op| OPS.iter().find(|o| o.0 == op).map_or("?", |o| o.1));
        egui::ComboBox::from_label("morphology").selected_text(name).show_ui(ui, |ui| {
            ui.selectable_value(&mut params.morphology, None, "none");
            for (op, label) in OPS {
                ui.selectable_value(&mut params.morphology, Some(op), label);
            }
        });
        let (kind, mut size) = match params.element {
            StructuringElement::Disc(r) => (0, r),
            StructuringElement::Square(n) => (1, n as f32),
            StructuringElement::Ball(r) => (2, r),
            StructuringElement::Footprint { width, .. } => (1, width as f32),
        };
        let mut new_kind = kind;
        ui.horizontal(|ui| {
            ui.radio_value(&mut new_kind, 0, "disc");
            ui.radio_value(&mut new_kind, 1, "square");
            ui.radio_value(&mut new_kind, 2, "ball");
        });
        ui.add(egui::Slider::new(&mut size, 1.0..=10.0).step_by(0.5).text("element size"));
        params.element = match new_kind {
            0 => StructuringElement::Disc(size),
            1 => StructuringElement::Square((size.round() as usize).max(1)),
            _ => StructuringElement::Ball(size),
        };
        ui.checkbox(&mut params.basins, "colour by watershed basin");
        ui.separator();
        ui.horizontal(|ui| {
            ui.radio_value(&mut params.polygon_mode, PolygonMode::Fill, "faces");
            ui.radio_value(&mut params.polygon_mode, PolygonMode::Line, "wireframe");
            ui.radio_value(&mut params.polygon_mode, PolygonMode::Point, "points");
        });
        ui.horizontal(|ui| {
            ui.radio_value(&mut params.shading, ShadeModel::Flat, "flat");
            ui.radio_value(&mut params.shading, ShadeModel::Gouraud, "Gouraud");
            ui.radio_value(&mut params.shading, ShadeModel::Phong, "Phong");
        });
        ui.add(egui::Slider::new(&mut params.transparency, 0.0..=0.9).text("transparency"));
        ui.checkbox(&mut params.spin, "spin");
        ui.separator();
        match &status.recording {
            Some(to) => ui.colored_label(egui::Color32::RED, format!("REC to {to} (R stops)")),
            None => ui.label("S: screenshot · R: record · drag: orbit · wheel: zoom"),
        };
        if !status.message.is_empty() {
            ui.label(&status.message);
        }
    });
}
