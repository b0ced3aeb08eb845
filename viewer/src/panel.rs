//! The demo's egui panel: terrain size, roughness and seed, morphology operation and structuring element,
//! watershed colouring, render mode, shading model, transparency, spin, and the frame rate; and the Water section:
//! rain, drops (shape, size, colour by phase), runoff, wind, the simulation's controls and its live figures.

use scenegraph::{PolygonMode, ShadeModel, SpriteShape};
use terrain::FractalMethod;
use terrain::morphology::{MorphOp, StructuringElement};
use water::RunoffModel;

use crate::demo::{DemoParams, WaterDemo, WatershedMethod};
use crate::hover::HoverInfo;

/// The water's live figures.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WaterStatus {
    /// The water's balance.
    pub balance: water::Balance,
    /// One quantum, m³.
    pub quantum: f64,
    /// Simulated seconds.
    pub time: f64,
    /// Wall time of the last frame's steps, ms.
    pub step_ms: f64,
    /// Drops drawn (live).
    pub live: usize,
    /// Pits on the terrain, and how many hold water.
    pub pits: (usize, usize),
    /// With lakes on: lakes holding water, how many are full (spilling), the highest level and the largest area
    /// (m²).
    pub lakes: Option<(usize, usize, f32, f64)>,
    /// Steps dropped from a slow frame's backlog.
    pub dropped_steps: u64,
    /// The last error of a step.
    pub error: Option<String>,
    /// On a map bigger than the water simulates: the vertices a side of the central window it runs on.
    pub window: Option<(usize, usize)>,
}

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
    /// Whether the help overlay (F1 or ?) is shown.
    pub help: bool,
    /// The water's figures, when it rains.
    pub water: Option<WaterStatus>,
    /// The terrain under the cursor (the core's PickCanvas on the terrain).
    pub hover: Option<HoverInfo>,
    /// The last point a click made the orbit's centre (world coordinates).
    pub orbit_center: Option<glam::DVec3>,
    /// A terrain or rain being made on the worker thread: its step, the fraction done, seconds so far.
    pub work: Option<(&'static str, f32, f32)>,
    /// Set by the panel's Cancel button (the window stops the worker and clears it).
    pub cancel: std::cell::Cell<bool>,
    /// Set by the panel's save button: where the window writes the terrain's height map.
    pub save: std::cell::RefCell<Option<std::path::PathBuf>>,
}

impl PanelStatus {
    /// What the window prints when it closes besides its frame count: the terrain under the cursor and the orbit
    /// centre a click set, when there are.
    pub fn summary(&self) -> String {
        let mut s = String::new();
        if let Some(h) = &self.hover {
            s += &format!("; under the cursor: {}", h.text());
        }
        if let Some(c) = self.orbit_center {
            s += &format!("; orbit centre ({:.3}, {:.3}, {:.3})", c.x, c.y, c.z);
        }
        s
    }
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

/// The keys, as the help overlay lists them.
pub const KEYS_HELP: &[(&str, &str)] = &[
    ("left drag", "orbit around the centre"),
    ("right drag", "move the centre"),
    ("left click", "orbit around the point clicked"),
    ("hover", "height, slope, basin, water depth under the cursor"),
    ("wheel, middle drag", "zoom"),
    ("↑ ↓", "walk forward, back (Shift runs)"),
    ("← →", "turn (Alt: step sideways)"),
    ("PageUp PageDown", "look up, down (Alt: rise, sink)"),
    ("Home", "back to the view that frames the terrain"),
    ("S, F12", "screenshot"),
    ("R", "start or stop recording"),
    ("F1, ?", "this help"),
];

/// The help overlay, when `status.help` is on.
pub fn help_overlay(ctx: &egui::Context, status: &PanelStatus) {
    if !status.help {
        return;
    }
    egui::Window::new("Keys").anchor(egui::Align2::RIGHT_TOP, [-12.0, 12.0]).resizable(false).show(ctx, |ui| {
        egui::Grid::new("keys").num_columns(2).show(ui, |ui| {
            for (key, what) in KEYS_HELP {
                ui.label(*key);
                ui.label(*what);
                ui.end_row();
            }
        });
    });
}

/// The panel over a model (`viewer MODEL`): the figures only (the demo's controls act on the terrain).
pub fn model_panel(ctx: &egui::Context, status: &PanelStatus) {
    egui::Window::new("Model").default_pos([12.0, 12.0]).resizable(false).show(ctx, |ui| {
        let fps = if status.fps > 0.0 { format!("{:.1} fps · ", status.fps) } else { String::new() };
        ui.label(format!("{fps}{} triangles · {} draws", status.triangles, status.draw_calls));
        ui.label("drag to orbit, wheel to zoom; F1 or ? lists the keys");
        if !status.message.is_empty() {
            ui.label(&status.message);
        }
    });
}

/// Draws the panel, editing `params` in place.
pub fn demo_panel(ctx: &egui::Context, params: &mut DemoParams, status: &PanelStatus) {
    egui::Window::new("Terrain").default_pos([12.0, 12.0]).resizable(false).vscroll(true).show(ctx, |ui| {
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
        ui.horizontal(|ui| {
            ui.checkbox(&mut params.spin, "spin");
            ui.checkbox(&mut params.lod, "level of detail");
        });
        ui.separator();
        match &status.recording {
            Some(to) => ui.colored_label(egui::Color32::RED, format!("REC to {to} (R stops)")),
            None => ui.label("S: screenshot · R: record · drag: orbit · wheel: zoom"),
        };
        egui::CollapsingHeader::new("Water").default_open(false).show(ui, |ui| {
            water_section(ui, &mut params.water, status.water.as_ref());
        });
        egui::CollapsingHeader::new("Terrain tools").default_open(false).show(ui, |ui| {
            tools_section(ui, params, status);
        });
        // Below the controls, so that these lines (changing with the cursor) never move them.
        if let Some((step, done, seconds)) = status.work {
            ui.horizontal(|ui| {
                let bar = egui::ProgressBar::new(done).text(format!("{step}… {seconds:.1} s")).desired_width(180.0);
                ui.add(bar);
                if ui.button("Cancel").clicked() {
                    status.cancel.set(true);
                }
            });
        }
        match &status.hover {
            Some(h) => {
                let basin = h.basin.map_or("none".to_string(), |b| b.to_string());
                ui.label(format!("under the cursor: height {:.2}, slope {:.1}°", h.height, h.slope_deg));
                let water = h.water_depth.map_or("dry".to_string(), |d| format!("water {d:.3} deep"));
                ui.label(format!("basin {basin} · {water} · x {:.1}, z {:.1}", h.map.0, h.map.1));
            }
            None => {
                ui.label("under the cursor: sky");
            }
        }
        // Last, so that a message (a screenshot written) never moves the controls above.
        if !status.message.is_empty() {
            ui.label(&status.message);
        }
    });
}

/// The thesis's other tools: the generation method, the watershed method of the basin colouring, the depressions
/// tinted, morphing towards a second terrain, loading and saving a height map.
fn tools_section(ui: &mut egui::Ui, params: &mut DemoParams, status: &PanelStatus) {
    ui.horizontal(|ui| {
        ui.label("method");
        ui.radio_value(&mut params.method, FractalMethod::Midpoint, "midpoint");
        ui.radio_value(&mut params.method, FractalMethod::DiamondSquare, "diamond-square");
    });
    ui.horizontal(|ui| {
        ui.label("basins by");
        ui.radio_value(&mut params.watershed, WatershedMethod::RainLowest, "rain (lowest)");
        ui.radio_value(&mut params.watershed, WatershedMethod::RainSteepest, "rain (steepest)");
        ui.radio_value(&mut params.watershed, WatershedMethod::Flooding, "flooding");
    });
    ui.checkbox(&mut params.lakes_tinted, "tint the depressions (lakes at the brim)");
    let mut morph = params.morph_seed.is_some();
    ui.horizontal(|ui| {
        ui.checkbox(&mut morph, "morph to seed");
        let mut seed = params.morph_seed.unwrap_or(params.seed.wrapping_add(1));
        ui.add_enabled(morph, egui::DragValue::new(&mut seed));
        params.morph_seed = morph.then_some(seed);
    });
    ui.add_enabled(
        morph && !params.morph_animate,
        egui::Slider::new(&mut params.morph_weight, 0.0..=1.0).text("morph"),
    );
    ui.horizontal(|ui| {
        // The thesis's animated morph: the core's MorphInterpolator on an Alpha, 0 → 1 → 0.
        ui.add_enabled(morph, egui::Checkbox::new(&mut params.morph_animate, "animate (Alpha)"));
        ui.add_enabled(
            morph && params.morph_animate,
            egui::DragValue::new(&mut params.morph_period_s).range(0.2..=3600.0).suffix(" s a cycle"),
        );
    });
    let id = egui::Id::unique("terrain file");
    let mut path: String = ui
        .data_mut(|d| d.get_temp::<String>(id))
        .unwrap_or_else(|| params.terrain_file.as_ref().map_or("terrain.tif".into(), |p| p.display().to_string()));
    ui.horizontal(|ui| {
        ui.add(egui::TextEdit::singleline(&mut path).desired_width(150.0));
        if ui.button("load").on_hover_text("any format `terrain` reads").clicked() {
            params.terrain_file = Some(std::path::PathBuf::from(&path));
        }
        if ui.button("save").on_hover_text(".tif .asc .npy .png .r32 …").clicked() {
            *status.save.borrow_mut() = Some(std::path::PathBuf::from(&path));
        }
        if params.terrain_file.is_some() && ui.button("fractal").clicked() {
            params.terrain_file = None;
        }
    });
    ui.data_mut(|d| d.insert_temp(id, path));
    ramp_editor(ui, &mut params.ramp);
}

/// The height colour ramp: each stop's position (0 lowest, 1 highest) and colour; stops can be added and removed.
fn ramp_editor(ui: &mut egui::Ui, ramp: &mut terrain::grid::ColorRamp) {
    let mut stops = ramp.stops().to_vec();
    let mut changed = false;
    ui.label("height colours");
    let mut remove = None;
    for (k, (t, c)) in stops.iter_mut().enumerate() {
        ui.horizontal(|ui| {
            changed |= ui.add(egui::DragValue::new(t).range(0.0..=1.0).speed(0.005).fixed_decimals(2)).changed();
            let mut rgb = c.to_array();
            if ui.color_edit_button_rgb(&mut rgb).changed() {
                *c = glam::Vec3::from_array(rgb);
                changed = true;
            }
            if ui.small_button("−").on_hover_text("remove this stop").clicked() {
                remove = Some(k);
            }
        });
    }
    if let Some(k) = remove.filter(|_| stops.len() > 1) {
        stops.remove(k);
        changed = true;
    }
    ui.horizontal(|ui| {
        if ui.button("add a stop").clicked() {
            let (t, c) = stops.last().copied().unwrap_or((1.0, glam::Vec3::ONE));
            stops.push(((t + 1.0) / 2.0, c));
            changed = true;
        }
        if ui.button("default colours").clicked() {
            stops = terrain::grid::ColorRamp::default().stops().to_vec();
            changed = true;
        }
    });
    // A new ramp makes a new terrain mesh (on the worker, as every terrain change).
    if changed && let Ok(r) = terrain::grid::ColorRamp::new(stops) {
        *ramp = r;
    }
}

fn water_section(ui: &mut egui::Ui, w: &mut WaterDemo, status: Option<&WaterStatus>) {
    ui.horizontal(|ui| {
        ui.checkbox(&mut w.rain, "rain");
        if ui.button("thesis mode").on_hover_text("recycled boxes, per-axis runoff").clicked() {
            *w = WaterDemo { resets: w.resets + 1, ..WaterDemo::thesis() };
        }
        if ui.button("defaults").clicked() {
            *w = WaterDemo { resets: w.resets + 1, ..WaterDemo::default() };
        }
    });
    ui.add(egui::Slider::new(&mut w.rate_mm_h, 1.0..=200.0).logarithmic(true).text("rate (mm/h)"));
    ui.checkbox(&mut w.marshall_palmer, "Marshall–Palmer diameters");
    ui.add_enabled(!w.marshall_palmer, egui::Slider::new(&mut w.diameter_mm, 0.5..=6.0).text("diameter (mm)"));
    ui.add(egui::Slider::new(&mut w.start_height, 1.0..=100.0).text("start height (m)"));
    let mut capacity = w.capacity as u32;
    ui.add(egui::Slider::new(&mut capacity, 1_000..=1_000_000).logarithmic(true).text("capacity"));
    w.capacity = capacity as usize;
    ui.horizontal(|ui| {
        ui.radio_value(&mut w.shape, SpriteShape::Billboard, "sprite");
        ui.radio_value(&mut w.shape, SpriteShape::Box, "box");
        ui.radio_value(&mut w.shape, SpriteShape::Sphere, "sphere");
    });
    ui.add(egui::Slider::new(&mut w.size, 0.2..=8.0).text("drop size (m)"));
    ui.horizontal(|ui| {
        ui.checkbox(&mut w.color_by_phase, "colour by phase")
            .on_hover_text("air blue-white · ground deep blue · pooled (resting) orange");
        ui.checkbox(&mut w.size_by_volume, "size by volume")
            .on_hover_text("each drop drawn at the size of its water: merged drops larger, splashes smaller");
    });
    ui.horizontal(|ui| {
        ui.label("runoff");
        ui.radio_value(&mut w.runoff, RunoffModel::Plane, "plane");
        ui.radio_value(&mut w.runoff, RunoffModel::ThesisPerAxis, "thesis");
    });
    ui.add(egui::Slider::new(&mut w.mu, 0.0..=1.0).text("friction µ"));
    ui.add(egui::Slider::new(&mut w.wind_speed, 0.0..=30.0).text("wind (m/s)"));
    ui.add(egui::Slider::new(&mut w.wind_deg, 0.0..=360.0).text("towards (°)"));
    ui.add(egui::Slider::new(&mut w.gustiness, 0.0..=10.0).text("gusts (m/s)"));
    ui.horizontal(|ui| {
        ui.checkbox(&mut w.paused, "pause");
        if ui.button("step").clicked() {
            w.single_steps += 1;
        }
        if ui.button("reset").clicked() {
            w.resets += 1;
        }
        ui.add(egui::DragValue::new(&mut w.seed));
    });
    ui.add(egui::Slider::new(&mut w.time_scale, 0.1..=10.0).logarithmic(true).text("time scale"));
    ui.horizontal(|ui| {
        ui.checkbox(&mut w.lakes, "lakes");
        ui.checkbox(&mut w.show_lakes, "show lake surfaces");
    });
    ui.add(egui::Slider::new(&mut w.time_lapse, 1.0..=1000.0).logarithmic(true).text("water time-lapse ×"));
    ui.horizontal(|ui| {
        ui.checkbox(&mut w.merge, "merge & split");
        ui.add_enabled(w.merge, egui::Slider::new(&mut w.weber_critical, 10.0..=5000.0).logarithmic(true).text("We_c"));
    });
    ui.add(egui::Slider::new(&mut w.evaporation_mm_h, 0.0..=100.0).text("evaporation (mm/h)"));
    ui.add(egui::Slider::new(&mut w.infiltration_mm_h, 0.0..=100.0).text("infiltration (mm/h)"));
    ui.horizontal(|ui| {
        let mut on = w.interact.is_some();
        ui.checkbox(&mut on, "drops interact (PBF)")
            .on_hover_text("Position Based Fluids on the ground drops: they occupy space");
        let mut passes = w.interact.unwrap_or(3);
        ui.add_enabled(on, egui::Slider::new(&mut passes, 1..=10).text("passes"));
        w.interact = on.then_some(passes);
    });
    ui.add_enabled_ui(w.interact.is_some(), |ui| {
        ui.horizontal(|ui| {
            ui.checkbox(&mut w.pool_particles, "lakes of particles")
                .on_hover_text("drops reaching their pit stay particles and pile up into a body with a flat top");
            ui.add_enabled(w.pool_particles, egui::Checkbox::new(&mut w.convert_at_rest, "convert at rest"))
                .on_hover_text("pooled particles at rest join the lake model, so their count stays bounded");
        });
    });
    if let Some(s) = status {
        let b = &s.balance;
        let m3 = |c: water::Counter| c.quanta as f64 * s.quantum;
        ui.separator();
        ui.label(format!("t {:.1} s · {} drops drawn · {:.1} ms", s.time, s.live, s.step_ms));
        if let Some((w, h)) = s.window {
            ui.label(format!("water on the central {w} × {h} vertices"));
        }
        ui.label(format!("emitted {} · refused {}", b.emitted.drops, b.refused.drops));
        ui.label(format!("in air {} · on ground {} · pooled {}", b.in_air.drops, b.on_ground.drops, b.resting.drops));
        match s.lakes {
            Some((n, full, highest, largest)) => {
                ui.label(format!("in lakes {:.1} m³ · {n} lakes, {full} spilling", m3(b.in_lakes)));
                if n > 0 {
                    ui.label(format!("highest level {highest:.2} m · largest {largest:.0} m²"));
                }
            }
            None => {
                ui.label(format!("settled {:.2} m³ in {} of {} pits", m3(b.settled), s.pits.1, s.pits.0));
            }
        }
        ui.label(format!("off map {:.2} m³", m3(b.off_map)));
        if b.merged.drops + b.split.drops > 0 {
            ui.label(format!("merged {} · split {}", b.merged.drops, b.split.drops));
        }
        if b.evaporated.quanta + b.infiltrated.quanta > 0 {
            ui.label(format!("evaporated {:.2} m³ · soaked in {:.2} m³", m3(b.evaporated), m3(b.infiltrated)));
        }
        if b.is_balanced() {
            ui.label(format!("balanced: {:.2} m³ emitted", m3(b.emitted)));
        } else {
            ui.colored_label(egui::Color32::RED, "balance FAILED: water lost or created");
        }
        if s.dropped_steps > 0 {
            ui.label(format!("{} steps dropped (slow frames)", s.dropped_steps));
        }
        if let Some(e) = &s.error {
            ui.colored_label(egui::Color32::RED, e);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_help_overlay_lists_the_keys_when_on() {
        let ctx = egui::Context::default();
        let shapes = |help: bool| {
            let status = PanelStatus { help, ..Default::default() };
            let mut out = ctx.run_ui(Default::default(), |ui| help_overlay(ui.ctx(), &status));
            out.textures_delta.clear();
            out.shapes.len()
        };
        let _ = shapes(true);
        assert!(shapes(true) > KEYS_HELP.len(), "a label per key and its meaning");
        assert_eq!(shapes(false), 0);
    }
}
