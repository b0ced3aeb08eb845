//! The window: a winit event loop showing the demo, orbit navigation through the core's `OrbitBehavior` (the
//! window's mouse and keys become the core's input events, delivered by `universe.tick`), the egui panel, an FPS
//! counter, a screenshot key (S or F12) and a recording key (R).

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use scenegraph::behavior::input::{InputEvent, Key, MouseButton};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{Key as WinitKey, NamedKey};
use winit::window::{Window, WindowId};

use crate::demo::{DemoParams, DemoScene};
use crate::error::ViewerError;
use crate::hover::{Hover, set_orbit_center};
use crate::model::ModelScene;
use crate::overlay::Overlay;
use crate::pacing::{InputPacer, Pace};
use crate::panel::{PanelStatus, demo_panel, help_overlay, model_panel};
use crate::prepare::Worker;
use crate::present::Present;
use crate::record::{RecordTarget, Recorder};
use crate::renderer::Renderer;

/// How the window runs.
pub struct WindowOptions {
    /// Inner size in pixels.
    pub width: u32,
    /// Inner size in pixels.
    pub height: u32,
    /// Stop after this many frames (and write `out`); run until closed when `None`.
    pub frames: Option<u32>,
    /// Where the last frame goes when the window stops by itself.
    pub out: Option<PathBuf>,
    /// Record from the first frame.
    pub record: Option<RecordTarget>,
    /// Where the R key records to.
    pub record_dir: PathBuf,
    /// The demo's starting parameters.
    pub params: DemoParams,
    /// A model file to show instead of the demo (see [`crate::model`]); the panel then shows only the figures.
    pub model: Option<PathBuf>,
    /// When to anti-alias.
    pub msaa: crate::renderer::Setting,
    /// When to draw the sun's shadows.
    pub shadows: crate::renderer::Setting,
}

/// What the window shows.
enum Shown {
    Demo(Box<DemoScene>),
    Model(Box<ModelScene>),
}

impl Shown {
    fn universe(&mut self) -> &mut scenegraph::VirtualUniverse {
        match self {
            Shown::Demo(d) => &mut d.universe,
            Shown::Model(m) => &mut m.universe,
        }
    }
}

/// Why the window did not run.
#[derive(Debug, thiserror::Error)]
pub enum WindowError {
    /// There is no display to open a window on (the caller renders headless instead).
    #[error("no display available ({0})")]
    NoDisplay(String),
    /// The window ran and failed.
    #[error(transparent)]
    Failed(Box<dyn std::error::Error>),
}

/// Opens the window and runs the demo until it is closed (or `frames` have been drawn); returns a summary line.
pub fn run_window(options: WindowOptions) -> Result<String, WindowError> {
    if std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() && cfg!(unix) {
        return Err(WindowError::NoDisplay("neither DISPLAY nor WAYLAND_DISPLAY is set".into()));
    }
    let event_loop = EventLoop::new().map_err(|e| WindowError::NoDisplay(e.to_string()))?;
    let mut app = App { options, running: None, outcome: None };
    event_loop.run_app(&mut app).map_err(|e| WindowError::Failed(e.into()))?;
    app.outcome.unwrap_or_else(|| Ok("window closed".into()))
}

struct App {
    options: WindowOptions,
    running: Option<Running>,
    outcome: Option<Result<String, WindowError>>,
}

struct Running {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    renderer: Renderer,
    present: Present,
    overlay: Overlay,
    egui: egui_winit::State,
    scene: Shown,
    params: DemoParams,
    status: PanelStatus,
    events: Vec<InputEvent>,
    cursor: (f32, f32),
    start: Instant,
    frames: u32,
    fps_window: (Instant, u32),
    recorder: Option<Recorder>,
    screenshot: bool,
    screenshots: u32,
    hover: Hover,
    /// Where a left press that reached the orbit went down (a release close by is a click).
    press: Option<(f32, f32)>,
    /// A click to turn into the orbit's centre on the next frame.
    click: Option<(f32, f32)>,
    /// A new terrain or rain being made off the frame loop, and the frame count when it started.
    worker: Option<(Worker, u32)>,
    /// Input held back to the next frame.
    pacer: InputPacer<WindowEvent>,
    /// When the panel's lake figures were last counted.
    lakes_counted: Option<Instant>,
}

/// How often the panel counts the lakes again (a count reads every wet layer of the lake tree).
const LAKES_EVERY: std::time::Duration = std::time::Duration::from_millis(250);

/// How far (pixels) the cursor may move between press and release for a click rather than a drag.
const CLICK_SLOP: f32 = 4.0;

impl Running {
    fn new(event_loop: &ActiveEventLoop, o: &WindowOptions) -> Result<Self, WindowError> {
        let no_display = |e: &dyn std::fmt::Display| WindowError::NoDisplay(e.to_string());
        let attributes = Window::default_attributes()
            .with_title("viewer — terrain and water")
            .with_inner_size(winit::dpi::PhysicalSize::new(o.width, o.height));
        let window = Arc::new(event_loop.create_window(attributes).map_err(|e| no_display(&e))?);
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends: wgpu::Backends::PRIMARY,
            ..wgpu::InstanceDescriptor::new_with_display_handle(Box::new(event_loop.owned_display_handle()))
        });
        let surface = instance.create_surface(window.clone()).map_err(|e| no_display(&e))?;
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: Some(&surface),
            apply_limit_buckets: false,
        }))
        .map_err(|e| no_display(&e))?;
        let size = window.inner_size();
        let (w, h) = (size.width.max(1), size.height.max(1));
        let mut renderer = Renderer::from_adapter(&adapter, w, h).map_err(|e| WindowError::Failed(e.into()))?;
        renderer.use_msaa(o.msaa);
        renderer.use_shadows(o.shadows);
        let caps = surface.get_capabilities(&adapter);
        // A linear (non-sRGB) format shows the offscreen RGBA8 values as they are, like headless frames.
        let format = caps.formats.iter().copied().find(|f| !f.is_srgb()).or(caps.formats.first().copied());
        let mut config = surface
            .get_default_config(&adapter, w, h)
            .ok_or_else(|| no_display(&"the surface is not supported by the adapter"))?;
        config.format = format.unwrap_or(config.format);
        config.present_mode = wgpu::PresentMode::AutoVsync;
        surface.configure(renderer.device(), &config);
        let failed = |e: ViewerError| WindowError::Failed(e.into());
        let present = Present::new(renderer.device(), config.format).map_err(failed)?;
        let overlay = Overlay::new(renderer.device(), config.format);
        let egui = egui_winit::State::new(
            overlay.ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(renderer.device().limits().max_texture_dimension_2d as usize),
        );
        let scene = match &o.model {
            Some(path) => Shown::Model(Box::new(ModelScene::open(path).map_err(WindowError::Failed)?)),
            None => Shown::Demo(Box::new(DemoScene::build(&o.params).map_err(WindowError::Failed)?)),
        };
        let recorder = o.record.as_ref().map(|t| t.open(16)).transpose().map_err(failed)?;
        let now = Instant::now();
        Ok(Self {
            window,
            surface,
            config,
            renderer,
            present,
            overlay,
            egui,
            params: o.params.clone(),
            scene,
            status: PanelStatus::default(),
            events: Vec::new(),
            cursor: (0.0, 0.0),
            start: now,
            frames: 0,
            fps_window: (now, 0),
            recorder,
            screenshot: false,
            screenshots: 0,
            hover: Hover::default(),
            press: None,
            click: None,
            worker: None,
            lakes_counted: None,
            pacer: InputPacer::default(),
        })
    }

    fn resize(&mut self, w: u32, h: u32) -> Result<(), ViewerError> {
        if w == 0 || h == 0 {
            return Ok(());
        }
        self.renderer.resize(w, h)?;
        self.config.width = w;
        self.config.height = h;
        self.surface.configure(self.renderer.device(), &self.config);
        Ok(())
    }

    /// A window event that egui did not take, as the core's input (and the viewer's own keys).
    fn input(&mut self, event: &WindowEvent, record_dir: &std::path::Path) {
        let (x, y) = self.cursor;
        let e = match event {
            WindowEvent::CursorMoved { position, .. } => {
                self.cursor = (position.x as f32, position.y as f32);
                Some(InputEvent::MouseMoved { x: self.cursor.0, y: self.cursor.1 })
            }
            WindowEvent::MouseInput { state, button, .. } => {
                let button = match button {
                    winit::event::MouseButton::Left => Some(MouseButton::Left),
                    winit::event::MouseButton::Right => Some(MouseButton::Right),
                    winit::event::MouseButton::Middle => Some(MouseButton::Middle),
                    _ => None,
                };
                let pressed = *state == ElementState::Pressed;
                if button == Some(MouseButton::Left) {
                    if pressed {
                        self.press = Some((x, y));
                    } else if let Some((px, py)) = self.press.take()
                        && (x - px).hypot(y - py) <= CLICK_SLOP
                    {
                        self.click = Some((x, y));
                    }
                }
                button.map(|button| InputEvent::MouseButton { button, pressed, x, y })
            }
            WindowEvent::MouseWheel { delta, .. } => Some(InputEvent::MouseWheel {
                delta: match delta {
                    MouseScrollDelta::LineDelta(_, y) => *y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                },
            }),
            WindowEvent::KeyboardInput { event, .. } => {
                let key = core_key(&event.logical_key);
                let pressed = event.state == ElementState::Pressed;
                if pressed && !event.repeat {
                    match key {
                        Key::Char('s') | Key::Other(KEY_F12) => self.screenshot = true,
                        Key::Char('r') => self.toggle_recording(record_dir),
                        Key::Char('?') | Key::Other(KEY_F1) => self.status.help = !self.status.help,
                        _ => {}
                    }
                }
                Some(if pressed { InputEvent::KeyPressed(key) } else { InputEvent::KeyReleased(key) })
            }
            _ => None,
        };
        self.events.extend(e);
    }

    fn toggle_recording(&mut self, dir: &std::path::Path) {
        match self.recorder.take() {
            Some(r) => self.status.message = format!("recorded {} frames to {}", r.frames(), r.target().display()),
            None => match Recorder::directory(dir) {
                Ok(r) => self.recorder = Some(r),
                Err(e) => self.status.message = e.to_string(),
            },
        }
    }

    /// Reads the terrain under the cursor into the panel's status (not over the panel itself), and turns a click
    /// into the orbit's centre.
    fn pick_under_cursor(&mut self) {
        let Shown::Demo(scene) = &mut self.scene else { return };
        let size = (self.config.width, self.config.height);
        let over_panel = self.overlay.ctx.is_pointer_over_egui();
        let cursor = (self.cursor.0 as f64, self.cursor.1 as f64);
        if !over_panel {
            match self.hover.probe(scene, size, cursor) {
                Ok(info) => self.status.hover = info,
                Err(e) => self.status.message = format!("pick: {e}"),
            }
        }
        if let Some((x, y)) = self.click.take() {
            match self.hover.probe(scene, size, (x as f64, y as f64)) {
                Ok(Some(info)) => match set_orbit_center(scene, info.world) {
                    Ok(true) => {
                        self.status.message = format!("orbit centre: {}", info.text());
                        self.status.orbit_center = Some(info.world);
                    }
                    Ok(false) => {}
                    Err(e) => self.status.message = format!("orbit centre: {e}"),
                },
                Ok(None) => {}
                Err(e) => self.status.message = format!("pick: {e}"),
            }
        }
    }

    /// Applies the panel's changes once a drag is over (a rebuild per slider step would stall): what changes in
    /// place at once, a new terrain or rain on the worker thread — the old scene stays live meanwhile, the panel
    /// shows the worker's progress and can cancel it, and the scene takes the result in when it is done.
    fn apply_panel(&mut self) {
        let Shown::Demo(scene) = &mut self.scene else { return };
        if let Some(path) = self.status.save.take() {
            self.status.message = match terrain::io::save(&scene.map, &path) {
                Ok(()) => format!("wrote {}", path.display()),
                Err(e) => format!("cannot save: {e}"),
            };
        }
        if self.status.cancel.take()
            && let Some((w, _)) = self.worker.take()
        {
            w.cancel();
            self.params = scene.params.clone();
            self.status.message = "cancelled".into();
        }
        let dragging = self.overlay.ctx.input(|i| i.pointer.any_down());
        if self.params != scene.params && !dragging {
            if scene.needs_job(&self.params) {
                if self.worker.as_ref().is_none_or(|(w, _)| *w.params() != self.params) {
                    // A newer change replaces a job still running.
                    if let Some((old, _)) = self.worker.take() {
                        old.cancel();
                    }
                    self.worker = Some((Worker::start(scene.job(&self.params)), self.frames));
                }
            } else {
                if let Err(e) = scene.apply(&self.params.clone()) {
                    self.status.message = format!("cannot apply: {e}");
                    self.params = scene.params.clone();
                }
                // The water may have changed (a reset, lakes on or off): its lakes are counted again.
                self.lakes_counted = None;
            }
        }
        self.status.work = None;
        if let Some((worker, started)) = &mut self.worker {
            let (step, done) = worker.progress();
            self.status.work = Some((step, done, worker.elapsed()));
            if let Some(result) = worker.try_finish() {
                let (seconds, meanwhile) = (worker.elapsed(), self.frames - *started);
                self.worker = None;
                self.status.work = None;
                self.lakes_counted = None;
                match result.map_err(|e| e as Box<dyn std::error::Error>).and_then(|p| scene.install(p)) {
                    Ok(()) => println!(
                        "viewer: made the {}×{} terrain in {seconds:.2} s off the frame loop ({meanwhile} frames drawn \
                         meanwhile)",
                        scene.map.width(),
                        scene.map.height()
                    ),
                    Err(e) => {
                        self.status.message = format!("cannot apply: {e}");
                        self.params = scene.params.clone();
                    }
                }
            }
        }
    }

    /// Advances the behaviors, draws, presents with the panel on top; returns the frame when it was read back.
    fn frame(&mut self, read_back: bool) -> Result<Option<image::RgbaImage>, Box<dyn std::error::Error>> {
        let now = self.start.elapsed().as_millis() as i64;
        let events = std::mem::take(&mut self.events);
        if let Shown::Demo(d) = &self.scene {
            d.set_viewport(self.config.width, self.config.height);
        }
        self.scene.universe().tick(now, &events)?;
        self.pick_under_cursor();
        self.renderer.draw(self.scene.universe(), None)?;
        let mut frame = None;
        if read_back || self.screenshot || self.recorder.is_some() {
            let img = self.renderer.read_frame()?;
            if self.screenshot {
                self.screenshot = false;
                let path = next_free_screenshot(std::path::Path::new("."), &mut self.screenshots);
                img.save(&path)?;
                self.status.message = format!("wrote {}", path.display());
            }
            if let Some(r) = &mut self.recorder {
                r.push(&img)?;
            }
            frame = Some(img);
        }
        self.status.triangles = self.renderer.stats.triangles;
        self.status.draw_calls = self.renderer.stats.draw_calls;
        if let Shown::Demo(d) = &self.scene {
            // The lakes are counted again at most every LAKES_EVERY (the rest of the figures every frame).
            let now = Instant::now();
            let stale = self.lakes_counted.is_none_or(|t| now.duration_since(t) >= LAKES_EVERY);
            let kept = if stale { None } else { self.status.water.as_ref().and_then(|w| w.lakes) };
            self.status.water = d.water_status_reusing(kept);
            if stale {
                self.lakes_counted = Some(now);
            }
        }
        self.status.recording = self.recorder.as_ref().map(|r| r.target().display().to_string());
        let surface_texture = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t) | wgpu::CurrentSurfaceTexture::Suboptimal(t) => Some(t),
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(self.renderer.device(), &self.config);
                None
            }
            _ => None,
        };
        if let Some(t) = surface_texture {
            let view = t.texture.create_view(&Default::default());
            self.present.copy(self.renderer.device(), self.renderer.queue(), self.renderer.color_texture(), &view);
            let input = self.egui.take_egui_input(&self.window);
            let (params, status, demo) = (&mut self.params, &self.status, matches!(self.scene, Shown::Demo(_)));
            let output = self.overlay.paint(
                self.renderer.device(),
                self.renderer.queue(),
                &view,
                [self.config.width, self.config.height],
                self.window.scale_factor() as f32,
                input,
                |ctx| {
                    if demo {
                        demo_panel(ctx, params, status)
                    } else {
                        model_panel(ctx, status)
                    }
                    help_overlay(ctx, status);
                },
            )?;
            self.egui.handle_platform_output(&self.window, output);
            self.window.pre_present_notify();
            self.renderer.queue().present(t);
        }
        self.apply_panel();
        self.frames += 1;
        self.fps_window.1 += 1;
        let elapsed = self.fps_window.0.elapsed().as_secs_f32();
        if elapsed >= 1.0 {
            self.status.fps = self.fps_window.1 as f32 / elapsed;
            self.fps_window = (Instant::now(), 0);
        }
        Ok(frame)
    }
}

/// winit's code for F12, kept in the core's `Key::Other`.
const KEY_F12: u32 = 0xF12;
/// winit's code for F1 (the help overlay).
const KEY_F1: u32 = 0xF1;

fn core_key(k: &WinitKey) -> Key {
    match k {
        WinitKey::Named(n) => match n {
            NamedKey::ArrowUp => Key::Up,
            NamedKey::ArrowDown => Key::Down,
            NamedKey::ArrowLeft => Key::Left,
            NamedKey::ArrowRight => Key::Right,
            NamedKey::PageUp => Key::PageUp,
            NamedKey::PageDown => Key::PageDown,
            NamedKey::Home => Key::Home,
            NamedKey::End => Key::End,
            NamedKey::Shift => Key::Shift,
            NamedKey::Control => Key::Control,
            NamedKey::Alt => Key::Alt,
            NamedKey::Escape => Key::Escape,
            NamedKey::Space => Key::Space,
            NamedKey::Enter => Key::Enter,
            NamedKey::F12 => Key::Other(KEY_F12),
            NamedKey::F1 => Key::Other(KEY_F1),
            _ => Key::Other(0),
        },
        WinitKey::Character(s) => s.chars().next().map_or(Key::Other(0), |c| Key::Char(c.to_ascii_lowercase())),
        _ => Key::Other(0),
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.running.is_none() {
            match Running::new(event_loop, &self.options) {
                Ok(r) => {
                    r.window.request_redraw();
                    self.running = Some(r);
                }
                Err(e) => {
                    self.outcome = Some(Err(e));
                    event_loop.exit();
                }
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, id: WindowId, event: WindowEvent) {
        let Some(r) = &mut self.running else { return };
        // Input paced to the frames (see `pacing`): what this frame must not see yet waits for the next.
        let pace = match &event {
            WindowEvent::MouseInput { state: ElementState::Pressed, .. } => Some(Pace::Press),
            WindowEvent::MouseInput { state: ElementState::Released, .. } => Some(Pace::Release),
            WindowEvent::CursorMoved { .. } => Some(Pace::Move),
            WindowEvent::MouseWheel { .. } | WindowEvent::KeyboardInput { .. } => Some(Pace::Other),
            _ => None,
        };
        let event = match pace {
            Some(pace) => match r.pacer.offer(pace, event) {
                Some(e) => e,
                None => {
                    r.window.request_redraw();
                    return;
                }
            },
            None => event,
        };
        self.route(event_loop, id, event);
    }
}

impl App {
    /// A window event this frame may see: to egui, then to the window's own handling and the core's input.
    fn route(&mut self, event_loop: &ActiveEventLoop, id: WindowId, event: WindowEvent) {
        let Some(r) = &mut self.running else { return };
        let response = r.egui.on_window_event(&r.window, &event);
        match &event {
            WindowEvent::CloseRequested => {
                self.outcome = Some(Ok(format!("window closed after {} frames{}", r.frames, r.status.summary())));
                event_loop.exit();
                return;
            }
            WindowEvent::KeyboardInput { event: k, .. }
                if k.logical_key == WinitKey::Named(NamedKey::Escape) && k.state == ElementState::Pressed =>
            {
                self.outcome = Some(Ok(format!("window closed after {} frames{}", r.frames, r.status.summary())));
                event_loop.exit();
                return;
            }
            WindowEvent::Resized(size) => {
                if let Err(e) = r.resize(size.width, size.height) {
                    r.status.message = e.to_string();
                }
            }
            WindowEvent::RedrawRequested => {
                let last = self.options.frames.is_some_and(|n| r.frames + 1 >= n);
                match r.frame(last) {
                    Ok(Some(img)) if last => {
                        let summary = match &self.options.out {
                            Some(out) => match img.save(out) {
                                Ok(()) => Ok(format!(
                                    "window: {} frames, last written to {} ({}×{}, {} triangles) on {}",
                                    r.frames,
                                    out.display(),
                                    img.width(),
                                    img.height(),
                                    r.status.triangles,
                                    r.renderer.adapter_info
                                )),
                                Err(e) => Err(WindowError::Failed(
                                    ViewerError::Write { path: out.clone(), reason: e.to_string() }.into(),
                                )),
                            },
                            None => Ok(format!("window: {} frames", r.frames)),
                        };
                        self.outcome = Some(summary);
                        event_loop.exit();
                    }
                    Ok(_) => r.window.request_redraw(),
                    Err(e) => {
                        self.outcome = Some(Err(WindowError::Failed(e)));
                        event_loop.exit();
                    }
                }
                self.replay_deferred(event_loop, id);
                return;
            }
            _ => {}
        }
        let pointer = matches!(
            event,
            WindowEvent::CursorMoved { .. } | WindowEvent::MouseInput { .. } | WindowEvent::MouseWheel { .. }
        );
        let kind = match &event {
            WindowEvent::CursorMoved { .. } => PointerEvent::Move,
            WindowEvent::MouseInput { state: ElementState::Released, .. } => PointerEvent::Release,
            WindowEvent::MouseInput { .. } => PointerEvent::Press,
            _ => PointerEvent::Other,
        };
        if reaches_core(kind, response.consumed, r.frames) {
            r.input(&event, &self.options.record_dir);
        } else if pointer {
            r.window.request_redraw();
        }
    }
}

impl App {
    /// After a frame: the input held back from it goes on now.
    fn replay_deferred(&mut self, event_loop: &ActiveEventLoop, window: WindowId) {
        let Some(r) = &mut self.running else { return };
        let ready = r.pacer.frame_done();
        if r.pacer.is_holding() {
            r.window.request_redraw();
        }
        for event in ready {
            self.route(event_loop, window, event);
        }
    }
}

/// The next `screenshot-NNN.png` in `dir` that does not exist yet (an earlier run's screenshots are never
/// overwritten), counting on from `last`.
fn next_free_screenshot(dir: &std::path::Path, last: &mut u32) -> PathBuf {
    loop {
        *last = last.saturating_add(1);
        let path = dir.join(format!("screenshot-{:03}.png", *last));
        if !path.exists() || *last == u32::MAX {
            return path;
        }
    }
}

/// What a window event is, for deciding who gets it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum PointerEvent {
    Move,
    Press,
    Release,
    Other,
}

/// Whether a window event reaches the core's behaviors (the orbit) besides egui. egui keeps what it uses (a press on
/// the panel); a press before the first frame is drawn is egui's too (the panel's area is not known yet, and a press
/// there would start an orbit and move a slider at once); cursor moves and button releases always reach the core,
/// so every drag ends at its release.
fn reaches_core(kind: PointerEvent, consumed_by_egui: bool, frames_drawn: u32) -> bool {
    match kind {
        PointerEvent::Move | PointerEvent::Release => true,
        PointerEvent::Press => !consumed_by_egui && frames_drawn > 0,
        PointerEvent::Other => !consumed_by_egui,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn screenshots_never_overwrite_an_earlier_runs() {
        let dir = std::env::temp_dir().join(format!("viewer-shots-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for n in [1, 2, 4] {
            std::fs::write(dir.join(format!("screenshot-{n:03}.png")), b"earlier run").unwrap();
        }
        let mut last = 0;
        assert_eq!(next_free_screenshot(&dir, &mut last), dir.join("screenshot-003.png"));
        std::fs::write(dir.join("screenshot-003.png"), b"this run").unwrap();
        assert_eq!(next_free_screenshot(&dir, &mut last), dir.join("screenshot-005.png"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_release_always_ends_a_drag_and_egui_keeps_its_presses() {
        // The stuck orbit: a press before the first frame (egui does not know the panel yet) went to both, the
        // release over the panel only to egui, and the orbit kept turning with no button held.
        assert!(!reaches_core(PointerEvent::Press, false, 0), "no press reaches the orbit before a frame");
        assert!(reaches_core(PointerEvent::Release, true, 5), "a release egui used still ends the orbit's drag");
        assert!(reaches_core(PointerEvent::Move, true, 5));
        assert!(!reaches_core(PointerEvent::Press, true, 5), "a press on the panel stays egui's");
        assert!(reaches_core(PointerEvent::Press, false, 5));
        assert!(!reaches_core(PointerEvent::Other, true, 5) && reaches_core(PointerEvent::Other, false, 0));
    }
}
