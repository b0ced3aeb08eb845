//! Input events of the core's own, which a viewer fills from its window system.

/// A key, as navigation behaviors need them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Key {
    /// Arrow up.
    Up,
    /// Arrow down.
    Down,
    /// Arrow left.
    Left,
    /// Arrow right.
    Right,
    /// Page up.
    PageUp,
    /// Page down.
    PageDown,
    /// Home.
    Home,
    /// End.
    End,
    /// Shift.
    Shift,
    /// Control.
    Control,
    /// Alt.
    Alt,
    /// Escape.
    Escape,
    /// Space.
    Space,
    /// Enter.
    Enter,
    /// A printable character (lower case for letters).
    Char(char),
    /// Any other key, by the window system's code.
    Other(u32),
}

/// A mouse button.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MouseButton {
    /// Left (rotate in Orbit).
    Left,
    /// Right (translate in Orbit).
    Right,
    /// Middle (zoom in Orbit).
    Middle,
}

/// One input event (Java3D's AWT events, window-system independent).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum InputEvent {
    /// A key went down.
    KeyPressed(Key),
    /// A key went up.
    KeyReleased(Key),
    /// A mouse button changed, at a window position in pixels.
    MouseButton {
        /// Which button.
        button: MouseButton,
        /// Pressed or released.
        pressed: bool,
        /// Pixel x.
        x: f32,
        /// Pixel y.
        y: f32,
    },
    /// The mouse moved to a window position in pixels.
    MouseMoved {
        /// Pixel x.
        x: f32,
        /// Pixel y.
        y: f32,
    },
    /// The wheel turned (positive away from the user), in lines.
    MouseWheel {
        /// Lines scrolled.
        delta: f32,
    },
}

/// Which kinds of input wake a behavior (Java3D `WakeupOnAWTEvent` masks).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct InputMask {
    /// Key presses and releases.
    pub keys: bool,
    /// Mouse buttons.
    pub mouse_buttons: bool,
    /// Mouse motion.
    pub mouse_motion: bool,
    /// The wheel.
    pub mouse_wheel: bool,
}

impl InputMask {
    /// Every kind.
    pub const ALL: InputMask = InputMask { keys: true, mouse_buttons: true, mouse_motion: true, mouse_wheel: true };
    /// Keys only.
    pub const KEYS: InputMask = InputMask { keys: true, mouse_buttons: false, mouse_motion: false, mouse_wheel: false };
    /// Mouse only.
    pub const MOUSE: InputMask = InputMask { keys: false, mouse_buttons: true, mouse_motion: true, mouse_wheel: true };

    /// Whether `e` is of a kind in the mask.
    pub fn matches(&self, e: &InputEvent) -> bool {
        match e {
            InputEvent::KeyPressed(_) | InputEvent::KeyReleased(_) => self.keys,
            InputEvent::MouseButton { .. } => self.mouse_buttons,
            InputEvent::MouseMoved { .. } => self.mouse_motion,
            InputEvent::MouseWheel { .. } => self.mouse_wheel,
        }
    }
}
