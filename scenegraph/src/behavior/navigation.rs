//! Navigation behaviors independent of the window system: Orbit (as Java3D's `OrbitBehavior`) and key navigation (as
//! `KeyNavigatorBehavior`), both driving a TransformGroup above a ViewPlatform from the core's input events.

use std::collections::HashSet;

use glam::{Mat4, Quat, Vec3};

use super::input::{InputEvent, InputMask, Key, MouseButton};
use super::wakeup::{WakeupCondition, WakeupCriterion};
use super::{Behavior, BehaviorContext};
use crate::handles::NodeId;
use crate::math::transform::Transform3D;

/// Rotate (left drag), translate (right drag) and zoom (middle drag, wheel) the view around a centre of rotation;
/// the Home key goes back to the home view (Java3D's `goHome`: the state the behavior started in, or the one
/// [`OrbitBehavior::set_home`] saved).
///
/// The target TransformGroup gets `T(center) · R_y(yaw) · R_x(pitch) · T(0, 0, distance)`: the eye looks at the
/// centre from `distance` away. It needs `ALLOW_TRANSFORM_WRITE` once live.
#[derive(Clone, Debug)]
pub struct OrbitBehavior {
    target: NodeId,
    /// Centre of rotation.
    pub center: Vec3,
    /// Distance from the centre.
    pub distance: f32,
    /// Rotation about the vertical axis (radians).
    pub yaw: f32,
    /// Rotation about the horizontal axis (radians), kept within ±89°.
    pub pitch: f32,
    /// Radians per pixel of drag.
    pub rotate_speed: f32,
    /// Fraction of the distance moved per pixel of drag.
    pub translate_speed: f32,
    /// Zoom factor exponent per wheel line (and per 100 pixels of middle drag).
    pub zoom_speed: f32,
    /// Offset of the eye across the view (x right, y up in the rotated frame), left by
    /// [`set_rotation_center`](Self::set_rotation_center) so that the view stays where it is.
    offset: Vec3,
    drag: Option<(MouseButton, f32, f32)>,
    home: Option<(Vec3, f32, f32, f32)>,
}

impl OrbitBehavior {
    /// Orbits `target` around `center` at `distance`.
    pub fn new(target: NodeId, center: Vec3, distance: f32) -> Self {
        Self {
            target,
            center,
            distance: distance.max(1e-3),
            yaw: 0.0,
            pitch: -0.4,
            rotate_speed: 0.01,
            translate_speed: 0.002,
            zoom_speed: 0.1,
            offset: Vec3::ZERO,
            drag: None,
            home: None,
        }
    }

    /// Makes the current centre, distance, yaw and pitch the home view (Java3D `setHomeTransform` and
    /// `setHomeRotationCenter` in one).
    pub fn set_home(&mut self) {
        self.home = Some((self.center, self.distance, self.yaw, self.pitch));
    }

    /// Goes back to the home view (Java3D `goHome`); the home is the starting state unless set.
    pub fn go_home(&mut self) {
        if let Some((c, d, y, p)) = self.home {
            (self.center, self.distance, self.yaw, self.pitch) = (c, d, y, p);
            self.offset = Vec3::ZERO;
        }
        self.drag = None;
    }

    /// Java3D `setRotationCenter`: later rotations turn about `center` (in the target's parent's coordinates), and
    /// the view does not move now — the eye keeps its place and direction, `distance` becomes the centre's depth
    /// along the view and the rest of the difference an offset across it. Zooming then moves the eye along its
    /// view direction, as Java3D's does. A non-finite centre, or one not in front of the eye, is ignored
    /// (returns false).
    pub fn set_rotation_center(&mut self, center: Vec3) -> bool {
        let rot = Quat::from_rotation_y(self.yaw) * Quat::from_rotation_x(self.pitch);
        let eye = self.center + rot * (self.offset + Vec3::new(0.0, 0.0, self.distance));
        let local = rot.inverse() * (eye - center);
        if !(center.is_finite() && local.is_finite() && local.z > 1e-3) {
            return false;
        }
        self.center = center;
        self.distance = local.z;
        self.offset = Vec3::new(local.x, local.y, 0.0);
        true
    }

    /// The centre rotations turn about (Java3D `getRotationCenter`).
    pub fn rotation_center(&self) -> Vec3 {
        self.center
    }

    /// The view platform transform for the current state.
    pub fn transform(&self) -> Mat4 {
        Mat4::from_translation(self.center)
            * Mat4::from_quat(Quat::from_rotation_y(self.yaw) * Quat::from_rotation_x(self.pitch))
            * Mat4::from_translation(self.offset + Vec3::new(0.0, 0.0, self.distance))
    }

    /// Applies one event to the state (no scene access; the behavior then writes the transform). An event with a
    /// non-finite position or delta is ignored, as is one that would make the state non-finite.
    pub fn handle(&mut self, e: &InputEvent) {
        let finite = match *e {
            InputEvent::MouseButton { x, y, .. } | InputEvent::MouseMoved { x, y } => x.is_finite() && y.is_finite(),
            InputEvent::MouseWheel { delta } => delta.is_finite(),
            _ => true,
        };
        if !finite {
            return;
        }
        let before = (self.center, self.distance, self.yaw, self.pitch, self.offset);
        self.apply(e);
        if !(self.center.is_finite() && self.distance.is_finite() && self.yaw.is_finite() && self.pitch.is_finite()) {
            (self.center, self.distance, self.yaw, self.pitch, self.offset) = before;
        }
    }

    fn apply(&mut self, e: &InputEvent) {
        match *e {
            InputEvent::MouseButton { button, pressed: true, x, y } => self.drag = Some((button, x, y)),
            InputEvent::MouseButton { pressed: false, .. } => self.drag = None,
            InputEvent::MouseMoved { x, y } => {
                if let Some((button, lx, ly)) = self.drag {
                    let (dx, dy) = (x - lx, y - ly);
                    match button {
                        MouseButton::Left => {
                            self.yaw -= dx * self.rotate_speed;
                            let lim = 89f32.to_radians();
                            self.pitch = (self.pitch - dy * self.rotate_speed).clamp(-lim, lim);
                        }
                        MouseButton::Right => {
                            let rot = Quat::from_rotation_y(self.yaw) * Quat::from_rotation_x(self.pitch);
                            let (right, up) = (rot * Vec3::X, rot * Vec3::Y);
                            self.center += (-dx * right + dy * up) * self.translate_speed * self.distance;
                        }
                        MouseButton::Middle => self.zoom(dy / 100.0),
                    }
                    self.drag = Some((button, x, y));
                }
            }
            InputEvent::MouseWheel { delta } => self.zoom(-delta),
            InputEvent::KeyPressed(Key::Home) => self.go_home(),
            _ => {}
        }
    }

    fn zoom(&mut self, steps: f32) {
        self.distance = (self.distance * (steps * self.zoom_speed).exp()).clamp(1e-3, 1e7);
    }

    fn write(&self, ctx: &mut BehaviorContext<'_>) {
        let r = Transform3D::from_mat4(self.transform()).and_then(|t| ctx.universe.set_transform(self.target, t));
        ctx.check(r);
    }
}

impl Behavior for OrbitBehavior {
    fn initialize(&mut self, ctx: &mut BehaviorContext<'_>) -> Option<WakeupCondition> {
        if self.home.is_none() {
            self.set_home();
        }
        self.write(ctx);
        Some(WakeupCriterion::Input(InputMask::ALL).into())
    }

    fn process_stimulus(&mut self, ctx: &mut BehaviorContext<'_>, _: &[WakeupCriterion]) -> Option<WakeupCondition> {
        let events = ctx.triggered_events;
        for e in events {
            self.handle(e);
        }
        self.write(ctx);
        Some(WakeupCriterion::Input(InputMask::ALL).into())
    }
}

/// Walk with the keys, as Java3D's `KeyNavigatorBehavior`: Up/Down move forward and back, Left/Right turn,
/// PageUp/PageDown look up and down, Alt+Left/Right step sideways, Alt+PageUp/PageDown rise and sink; Shift runs.
/// Movement is per second of the universe's clock while a key is held. Home goes back to where it started (not in
/// Java3D's).
#[derive(Clone, Debug)]
pub struct KeyNavigatorBehavior {
    target: NodeId,
    /// Eye position.
    pub position: Vec3,
    /// Heading (radians about +y).
    pub yaw: f32,
    /// Look up/down (radians).
    pub pitch: f32,
    /// Units per second.
    pub speed: f32,
    /// Radians per second.
    pub turn_rate: f32,
    held: HashSet<Key>,
    last_time: Option<i64>,
    home: Option<(Vec3, f32, f32)>,
}

impl KeyNavigatorBehavior {
    /// Navigates `target` from `position`.
    pub fn new(target: NodeId, position: Vec3) -> Self {
        Self {
            target,
            position,
            yaw: 0.0,
            pitch: 0.0,
            speed: 5.0,
            turn_rate: 1.0,
            held: HashSet::new(),
            last_time: None,
            home: None,
        }
    }

    /// The view platform transform for the current state.
    pub fn transform(&self) -> Mat4 {
        Mat4::from_translation(self.position)
            * Mat4::from_quat(Quat::from_rotation_y(self.yaw) * Quat::from_rotation_x(self.pitch))
    }

    /// Moves by the keys held for `dt` seconds.
    pub fn advance(&mut self, dt: f32) {
        let run = if self.held.contains(&Key::Shift) { 4.0 } else { 1.0 };
        let (v, w) = (self.speed * run * dt, self.turn_rate * dt);
        let alt = self.held.contains(&Key::Alt);
        let forward = Quat::from_rotation_y(self.yaw) * -Vec3::Z;
        let right = Quat::from_rotation_y(self.yaw) * Vec3::X;
        for k in self.held.clone() {
            match (k, alt) {
                (Key::Up, _) => self.position += forward * v,
                (Key::Down, _) => self.position -= forward * v,
                (Key::Left, false) => self.yaw += w,
                (Key::Right, false) => self.yaw -= w,
                (Key::Left, true) => self.position -= right * v,
                (Key::Right, true) => self.position += right * v,
                (Key::PageUp, false) => self.pitch = (self.pitch + w).min(1.55),
                (Key::PageDown, false) => self.pitch = (self.pitch - w).max(-1.55),
                (Key::PageUp, true) => self.position.y += v,
                (Key::PageDown, true) => self.position.y -= v,
                _ => {}
            }
        }
    }

    /// Applies a key event.
    pub fn handle(&mut self, e: &InputEvent) {
        match e {
            InputEvent::KeyPressed(Key::Home) => {
                if let Some((p, y, t)) = self.home {
                    (self.position, self.yaw, self.pitch) = (p, y, t);
                }
            }
            InputEvent::KeyPressed(k) => {
                self.held.insert(*k);
            }
            InputEvent::KeyReleased(k) => {
                self.held.remove(k);
            }
            _ => {}
        }
    }

    fn wake() -> Option<WakeupCondition> {
        Some(WakeupCondition::Or(vec![WakeupCriterion::Input(InputMask::KEYS), WakeupCriterion::ElapsedFrames(0)]))
    }
}

impl Behavior for KeyNavigatorBehavior {
    fn initialize(&mut self, ctx: &mut BehaviorContext<'_>) -> Option<WakeupCondition> {
        self.last_time = Some(ctx.time_ms);
        self.home.get_or_insert((self.position, self.yaw, self.pitch));
        let r = Transform3D::from_mat4(self.transform()).and_then(|t| ctx.universe.set_transform(self.target, t));
        ctx.check(r);
        Self::wake()
    }

    fn process_stimulus(&mut self, ctx: &mut BehaviorContext<'_>, _: &[WakeupCriterion]) -> Option<WakeupCondition> {
        let dt = (ctx.time_ms - self.last_time.unwrap_or(ctx.time_ms)) as f32 * 0.001;
        self.last_time = Some(ctx.time_ms);
        // Keys held during the last interval move us, then this tick's events change what is held.
        self.advance(dt);
        let events = ctx.triggered_events;
        for e in events {
            self.handle(e);
        }
        let r = Transform3D::from_mat4(self.transform()).and_then(|t| ctx.universe.set_transform(self.target, t));
        ctx.check(r);
        Self::wake()
    }
}
