//! Window input turned into the simulation's [`CameraInput`], and the list
//! of controls that the help overlay and the README show.
//!
//! Everything here takes plain winit values rather than window events, so
//! that it can be driven without a window.

use glam::{DVec3, Vec2};
use orrery_systems::camera::CameraInput;
use winit::dpi::PhysicalPosition;
use winit::event::{ElementState, MouseButton, MouseScrollDelta};
use winit::keyboard::KeyCode;

/// The short form of [`crate::ui::help::CONTROLS`] for the always-visible
/// overlay.
pub const CONTROLS_HINT: &str =
    "drag: orbit · wheel: zoom · 1-9, 0: bodies · C, WASD: fly · Space, ',' '.': time · F1: help";
/// The same line in compare mode.
pub const COMPARE_HINT: &str = "drag: turn every viewport · wheel: their altitude · F1: help";

/// Physical pixels of a touchpad's smooth scroll taken as one wheel step;
/// about what browsers scroll per notch, so both feel alike.
const PIXELS_PER_WHEEL_STEP: f64 = 100.0;

/// What a key asks of the app itself, beyond moving the camera.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KeyAction {
    Quit,
    /// Detach the camera from its body so that the flight keys move it.
    FreeFlight,
}

/// The free-flight keys, one bit each, so that a held key is remembered
/// until it is released.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum FlyKey {
    Forward,
    Back,
    Left,
    Right,
    Up,
    Down,
}

impl FlyKey {
    /// Keys by their position on the keyboard ([`KeyCode`] is physical),
    /// so that WASD sits under the left hand on any layout.
    fn of(code: KeyCode) -> Option<Self> {
        Some(match code {
            KeyCode::KeyW => Self::Forward,
            KeyCode::KeyS => Self::Back,
            KeyCode::KeyA => Self::Left,
            KeyCode::KeyD => Self::Right,
            KeyCode::KeyR => Self::Up,
            KeyCode::KeyF | KeyCode::ControlLeft | KeyCode::ControlRight => Self::Down,
            _ => return None,
        })
    }

    fn bit(self) -> u8 {
        1 << self as u8
    }
}

/// The number keys 1..9, 0 (main row or keypad) as body indices 0..9.
fn body_index(code: KeyCode) -> Option<usize> {
    let index = match code {
        KeyCode::Digit1 | KeyCode::Numpad1 => 0,
        KeyCode::Digit2 | KeyCode::Numpad2 => 1,
        KeyCode::Digit3 | KeyCode::Numpad3 => 2,
        KeyCode::Digit4 | KeyCode::Numpad4 => 3,
        KeyCode::Digit5 | KeyCode::Numpad5 => 4,
        KeyCode::Digit6 | KeyCode::Numpad6 => 5,
        KeyCode::Digit7 | KeyCode::Numpad7 => 6,
        KeyCode::Digit8 | KeyCode::Numpad8 => 7,
        KeyCode::Digit9 | KeyCode::Numpad9 => 8,
        KeyCode::Digit0 | KeyCode::Numpad0 => 9,
        _ => return None,
    };
    Some(index)
}

/// Wheel steps of a scroll, positive for scrolling up (away from the user),
/// which zooms in. `scale_factor` is the window's pixels per logical pixel,
/// so that a touchpad scrolls alike on any screen.
pub fn wheel_steps(delta: MouseScrollDelta, scale_factor: f64) -> f32 {
    match delta {
        MouseScrollDelta::LineDelta(_, lines) => lines,
        MouseScrollDelta::PixelDelta(pixels) => {
            // winit promises a positive, finite factor; anything else is
            // taken as 1 rather than scrolling to infinity.
            let scale = if scale_factor.is_finite() && scale_factor > 0.0 {
                scale_factor
            } else {
                1.0
            };
            (pixels.y / (PIXELS_PER_WHEEL_STEP * scale)) as f32
        }
    }
}

/// The input gathered between two frames.
#[derive(Clone, Debug, Default)]
pub struct InputState {
    /// Free-flight keys held, as [`FlyKey::bit`]s.
    fly_held: u8,
    /// Whether the left button went down over the 3D view and is still down.
    dragging: bool,
    /// The cursor's last position in the window, physical pixels.
    cursor: Option<PhysicalPosition<f64>>,
    /// What [`InputState::take`] hands over next.
    pending: CameraInput,
}

impl InputState {
    /// A key went down or up. Auto-repeats are ignored: held keys are
    /// tracked, and a repeated number key would restart its flight.
    pub fn key(&mut self, code: KeyCode, state: ElementState, repeat: bool) -> Option<KeyAction> {
        let pressed = state.is_pressed();
        if let Some(key) = FlyKey::of(code) {
            if pressed {
                self.fly_held |= key.bit();
            } else {
                self.fly_held &= !key.bit();
            }
            return None;
        }
        if !pressed || repeat {
            return None;
        }
        if let Some(index) = body_index(code) {
            self.pending.focus_index = Some(index);
            return None;
        }
        match code {
            KeyCode::Escape => Some(KeyAction::Quit),
            KeyCode::KeyC => Some(KeyAction::FreeFlight),
            _ => None,
        }
    }

    pub fn mouse_button(&mut self, button: MouseButton, state: ElementState) {
        if button == MouseButton::Left {
            self.dragging = state.is_pressed();
        }
    }

    /// The cursor moved to `position`; while dragging, the move is camera
    /// drag.
    pub fn cursor_moved(&mut self, position: PhysicalPosition<f64>) {
        if self.dragging
            && let Some(last) = self.cursor
        {
            self.pending.drag_px +=
                Vec2::new((position.x - last.x) as f32, (position.y - last.y) as f32);
        }
        self.cursor = Some(position);
    }

    /// The cursor left the window, so the next position starts afresh
    /// rather than jumping from where it left.
    pub fn cursor_left(&mut self) {
        self.cursor = None;
    }

    pub fn wheel(&mut self, delta: MouseScrollDelta, scale_factor: f64) {
        self.pending.zoom_steps += wheel_steps(delta, scale_factor);
    }

    /// The window lost the keyboard: releases of keys and buttons held now
    /// would never arrive, so forget them rather than fly on.
    pub fn release_all(&mut self) {
        self.fly_held = 0;
        self.dragging = false;
    }

    /// The camera input since the previous call, with the free-flight keys
    /// held now.
    pub fn take(&mut self) -> CameraInput {
        let held = |key: FlyKey| f64::from(u8::from(self.fly_held & key.bit() != 0));
        let axis = |positive, negative| held(positive) - held(negative);
        CameraInput {
            fly: DVec3::new(
                axis(FlyKey::Right, FlyKey::Left),
                axis(FlyKey::Up, FlyKey::Down),
                axis(FlyKey::Forward, FlyKey::Back),
            ),
            ..std::mem::take(&mut self.pending)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ElementState::{Pressed, Released};

    #[test]
    fn flight_keys_hold_until_released() {
        let mut input = InputState::default();
        for code in [KeyCode::KeyW, KeyCode::KeyD, KeyCode::KeyR] {
            assert_eq!(input.key(code, Pressed, false), None);
        }
        assert_eq!(input.take().fly, DVec3::new(1.0, 1.0, 1.0));
        // Still held on the next frame.
        assert_eq!(input.take().fly, DVec3::new(1.0, 1.0, 1.0));
        input.key(KeyCode::KeyW, Released, false);
        input.key(KeyCode::KeyS, Pressed, false);
        input.key(KeyCode::ControlLeft, Pressed, false);
        // Up and down together cancel.
        assert_eq!(input.take().fly, DVec3::new(1.0, 0.0, -1.0));
        input.key(KeyCode::KeyA, Pressed, false);
        input.key(KeyCode::KeyR, Released, false);
        assert_eq!(input.take().fly, DVec3::new(0.0, -1.0, -1.0));
        input.release_all();
        assert_eq!(input.take().fly, DVec3::ZERO);
    }

    #[test]
    fn number_keys_pick_bodies_once() {
        let mut input = InputState::default();
        input.key(KeyCode::Digit1, Pressed, false);
        assert_eq!(input.take().focus_index, Some(0));
        assert_eq!(input.take().focus_index, None);
        input.key(KeyCode::Numpad0, Pressed, false);
        assert_eq!(input.take().focus_index, Some(9));
        input.key(KeyCode::Digit3, Pressed, true);
        input.key(KeyCode::Digit4, Released, false);
        assert_eq!(input.take().focus_index, None);
    }

    #[test]
    fn app_keys() {
        let mut input = InputState::default();
        assert_eq!(
            input.key(KeyCode::Escape, Pressed, false),
            Some(KeyAction::Quit)
        );
        // F1 belongs to the UI's help, which egui sees.
        assert_eq!(input.key(KeyCode::F1, Pressed, false), None);
        assert_eq!(
            input.key(KeyCode::KeyC, Pressed, false),
            Some(KeyAction::FreeFlight)
        );
        // Space and the time keys belong to the UI's clock, which egui
        // sees; Space no longer flies up.
        for code in [
            KeyCode::Space,
            KeyCode::Comma,
            KeyCode::Period,
            KeyCode::Slash,
            KeyCode::KeyT,
        ] {
            assert_eq!(input.key(code, Pressed, false), None);
        }
        // F1 is not F, the down key.
        assert_eq!(input.take(), CameraInput::default());
    }

    #[test]
    fn drag_counts_only_with_the_left_button_down() {
        let mut input = InputState::default();
        input.cursor_moved(PhysicalPosition::new(10.0, 10.0));
        input.cursor_moved(PhysicalPosition::new(50.0, 10.0));
        assert_eq!(input.take().drag_px, Vec2::ZERO);
        input.mouse_button(MouseButton::Left, Pressed);
        input.cursor_moved(PhysicalPosition::new(53.0, 6.0));
        input.cursor_moved(PhysicalPosition::new(55.0, 7.0));
        assert_eq!(input.take().drag_px, Vec2::new(5.0, -3.0));
        input.cursor_left();
        input.cursor_moved(PhysicalPosition::new(500.0, 500.0));
        assert_eq!(input.take().drag_px, Vec2::ZERO);
        input.mouse_button(MouseButton::Right, Released);
        input.cursor_moved(PhysicalPosition::new(501.0, 500.0));
        assert_eq!(input.take().drag_px, Vec2::new(1.0, 0.0));
        input.mouse_button(MouseButton::Left, Released);
        input.cursor_moved(PhysicalPosition::new(600.0, 500.0));
        assert_eq!(input.take().drag_px, Vec2::ZERO);
    }

    #[test]
    fn wheel_lines_and_pixels() {
        assert_eq!(wheel_steps(MouseScrollDelta::LineDelta(0.0, 2.0), 1.0), 2.0);
        assert_eq!(
            wheel_steps(MouseScrollDelta::LineDelta(3.0, -1.0), 2.0),
            -1.0
        );
        let pixels = MouseScrollDelta::PixelDelta(PhysicalPosition::new(0.0, 150.0));
        assert_eq!(wheel_steps(pixels, 1.0), 1.5);
        // The same gesture on a screen of twice the density.
        let pixels = MouseScrollDelta::PixelDelta(PhysicalPosition::new(0.0, 300.0));
        assert_eq!(wheel_steps(pixels, 2.0), 1.5);
        assert!(wheel_steps(pixels, 0.0).is_finite());

        let mut input = InputState::default();
        input.wheel(MouseScrollDelta::LineDelta(0.0, 1.0), 1.0);
        input.wheel(MouseScrollDelta::LineDelta(0.0, 1.0), 1.0);
        assert_eq!(input.take().zoom_steps, 2.0);
        assert_eq!(input.take().zoom_steps, 0.0);
    }
}
