//! Where the panels open: docked down the two sides of the window, each
//! below those already there, so that no panel covers another when it
//! first opens and the centre of the view stays clear. Once a panel has
//! settled it is the user's to drag, and egui remembers where it went;
//! [`places`] and [`restore`] carry those places between runs.

use std::collections::HashMap;

/// Which side of the window a panel docks to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Left,
    Right,
}

/// Points between the window's edge, the toolbar and the panels.
const MARGIN: f32 = 8.0;
/// Points from the window's top to the first docked panel, below the
/// toolbar.
const TOP: f32 = 44.0;
/// The least height a docked panel is squeezed to, points.
const MIN_HEIGHT: f32 = 120.0;
/// A panel's size before it has measured itself, points.
const GUESSED_SIZE: egui::Vec2 = egui::vec2(300.0, 200.0);

/// The areas beside the panels that a panel must not cover: the toolbar
/// and the status line.
pub(super) const FIXED_AREAS: &[&str] = &["orrery toolbar", "status"];

/// The dock's memory, kept in egui's so that it lives exactly as long as
/// the window positions it decides.
#[derive(Clone, Debug, Default)]
struct DockMemory {
    /// The pass in which `placed` was filled.
    pass: u64,
    /// Docked panels placed so far in this pass, which later ones avoid.
    placed: Vec<egui::Rect>,
    /// Where the dock put each docked panel, to tell a user's drag by.
    forced: HashMap<egui::Id, egui::Pos2>,
    /// Panels the user dragged out of the dock, or that an earlier run left
    /// somewhere: egui keeps their places, and docked ones avoid them.
    floating: Vec<egui::Id>,
    /// Where an earlier run left floating panels, top-left corners.
    restored: HashMap<egui::Id, egui::Pos2>,
}

fn memory_id() -> egui::Id {
    egui::Id::unique("orrery dock")
}

/// The id of the docked window titled `title`, and of a fixed area named
/// so.
pub fn panel_id(title: &str) -> egui::Id {
    egui::Id::unique(title)
}

/// The window titled `title`, docked on `side` below the docked panels
/// drawn before it this frame, or on the other side where its own has no
/// room, and clear of the floating ones. Panels below move up when one
/// above closes. Dragging a panel takes it out of the dock. `open` is the
/// window's own flag, which its close button clears.
pub fn window<'a>(
    ctx: &egui::Context,
    title: &'a str,
    side: Side,
    open: &'a mut bool,
) -> egui::Window<'a> {
    let id = panel_id(title);
    let screen = ctx.content_rect();
    let shown = *open;
    let window = egui::Window::new(title).id(id).constrain(true).open(open);
    if !shown {
        return window;
    }
    let mut memory: DockMemory = ctx.data_mut(|d| d.get_temp(memory_id()).unwrap_or_default());
    let pass = ctx.cumulative_pass_nr();
    if memory.pass != pass {
        memory.pass = pass;
        memory.placed.clear();
    }
    let rect = ctx.memory(|m| m.area_rect(id));
    if let Some(restored) = memory.restored.remove(&id) {
        memory.floating.push(id);
        ctx.data_mut(|d| d.insert_temp(memory_id(), memory));
        return window.default_pos(restored);
    }
    // Moved while a drag that began on it goes on: egui's own nudges, to
    // keep a window on the screen, are not the user's.
    let dragged = match (memory.forced.get(&id), rect) {
        (Some(forced), Some(rect)) => {
            (rect.min - *forced).length() > 0.5
                && ctx.input(|i| {
                    i.pointer.is_decidedly_dragging()
                        && i.pointer.press_origin().is_some_and(|p| rect.contains(p))
                })
        }
        _ => false,
    };
    if dragged {
        memory.forced.remove(&id);
        memory.floating.push(id);
    }
    if memory.floating.contains(&id) {
        ctx.data_mut(|d| d.insert_temp(memory_id(), memory));
        return window;
    }
    let size = rect.map_or(GUESSED_SIZE, |r| r.size());
    let obstacles = obstacles(ctx, &memory);
    let place = free_place(screen, size, side, &obstacles);
    let height = size.y.min(screen.bottom() - MARGIN - place.y);
    memory
        .placed
        .push(egui::Rect::from_min_size(place, egui::vec2(size.x, height)));
    memory.forced.insert(id, place);
    ctx.data_mut(|d| d.insert_temp(memory_id(), memory));
    window
        .current_pos(place)
        .max_height((screen.bottom() - MARGIN - place.y).max(100.0))
}

/// The rectangles a docked panel must keep clear of: the docked panels
/// placed before it this frame, the floating panels and the fixed areas
/// shown last frame.
fn obstacles(ctx: &egui::Context, memory: &DockMemory) -> Vec<egui::Rect> {
    let shown = |other: egui::Id| {
        ctx.memory(|m| {
            m.areas()
                .visible_last_frame(&egui::LayerId::new(egui::Order::Middle, other))
                .then(|| m.area_rect(other))
                .flatten()
        })
    };
    let fixed = FIXED_AREAS.iter().map(|&name| panel_id(name));
    let mut rects: Vec<egui::Rect> = memory
        .floating
        .iter()
        .copied()
        .chain(fixed)
        .filter_map(shown)
        .collect();
    rects.extend(memory.placed.iter().copied());
    rects
}

/// The top-left corner, points, of the highest place on `side`, else on
/// the other side, where a panel of `size` fits within `screen` without
/// touching any of `obstacles`. Where it fits on neither side, it takes
/// the first place there where a shorter one would (and scrolls), and then
/// a column beside those already open, nearer the centre.
pub fn free_place(
    screen: egui::Rect,
    size: egui::Vec2,
    side: Side,
    obstacles: &[egui::Rect],
) -> egui::Pos2 {
    let edge = |side| match side {
        Side::Left => screen.left() + MARGIN,
        Side::Right => screen.right() - MARGIN - size.x,
    };
    let other = match side {
        Side::Left => Side::Right,
        Side::Right => Side::Left,
    };
    let edges = [edge(side), edge(other)];
    // Beside each obstacle, nearest the preferred edge first.
    let mut inner: Vec<f32> = obstacles
        .iter()
        .flat_map(|o| [o.right() + MARGIN, o.left() - MARGIN - size.x])
        .filter(|&x| x >= screen.left() + MARGIN && x + size.x <= screen.right() - MARGIN)
        .collect();
    inner.sort_by(|a, b| (a - edges[0]).abs().total_cmp(&(b - edges[0]).abs()));
    let fits = |x: f32, height: f32| {
        let mut y = screen.top() + TOP;
        while y + height <= screen.bottom() - MARGIN {
            let rect = egui::Rect::from_min_size(egui::pos2(x, y), egui::vec2(size.x, height));
            let blocking = obstacles
                .iter()
                .filter(|o| o.expand(MARGIN * 0.5).intersects(rect))
                .map(|o| o.bottom())
                .reduce(f32::max);
            match blocking {
                None => return Some(rect.min),
                Some(bottom) => y = bottom + MARGIN,
            }
        }
        None
    };
    let full = size.y.min(screen.height() - TOP - 2.0 * MARGIN);
    let squeezed = MIN_HEIGHT.min(full);
    let tries = edges
        .iter()
        .map(|&x| (x, full))
        .chain(edges.iter().map(|&x| (x, squeezed)))
        .chain(inner.iter().map(|&x| (x, full)));
    for (x, height) in tries {
        if let Some(place) = fits(x, height) {
            return place;
        }
    }
    egui::pos2(edges[0], screen.top() + TOP)
}

/// Where each panel dragged out of the dock is now, by title, top-left
/// corners in points, for the settings to keep; docked panels need none.
pub fn places(ctx: &egui::Context, titles: &[&str]) -> Vec<(String, [f32; 2])> {
    let memory: DockMemory = ctx.data_mut(|d| d.get_temp(memory_id()).unwrap_or_default());
    titles
        .iter()
        .filter(|title| memory.floating.contains(&panel_id(title)))
        .filter_map(|&title| {
            let rect = ctx.memory(|m| m.area_rect(panel_id(title)))?;
            Some((title.to_owned(), [rect.min.x, rect.min.y]))
        })
        .collect()
}

/// Puts the panels an earlier run had dragged out of the dock where it left
/// them.
pub fn restore(ctx: &egui::Context, places: &[(String, [f32; 2])]) {
    let mut memory: DockMemory = ctx.data_mut(|d| d.get_temp(memory_id()).unwrap_or_default());
    for (title, [x, y]) in places {
        if !(x.is_finite() && y.is_finite()) {
            continue;
        }
        memory.restored.insert(panel_id(title), egui::pos2(*x, *y));
    }
    ctx.data_mut(|d| d.insert_temp(memory_id(), memory));
}

/// Takes every panel back into the dock.
pub fn reset(ctx: &egui::Context) {
    ctx.data_mut(|d| d.remove::<DockMemory>(memory_id()));
    ctx.memory_mut(|m| m.reset_areas());
}

/// The rectangles of what the UI showed in a frame, points, as
/// `[left, top, right, bottom]`: what a test measures the layout by.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LayoutReport {
    pub screen: [f32; 4],
    /// The panels and fixed areas shown, by title or name.
    pub panels: Vec<(String, [f32; 4])>,
    /// The body labels drawn, by body name.
    pub labels: Vec<(String, [f32; 4])>,
}

fn corners(rect: egui::Rect) -> [f32; 4] {
    [rect.left(), rect.top(), rect.right(), rect.bottom()]
}

impl LayoutReport {
    /// The panels among `titles` and the fixed areas that `ctx` showed in
    /// its latest pass.
    pub fn panels(ctx: &egui::Context, titles: &[&str]) -> Self {
        let panels = titles
            .iter()
            .chain(FIXED_AREAS)
            .filter_map(|&title| {
                let id = panel_id(title);
                let rect = ctx.memory(|m| {
                    m.areas()
                        .visible_last_frame(&egui::LayerId::new(egui::Order::Middle, id))
                        .then(|| m.area_rect(id))
                        .flatten()
                })?;
                Some((title.to_owned(), corners(rect)))
            })
            .collect();
        Self {
            screen: corners(ctx.content_rect()),
            panels,
            labels: Vec::new(),
        }
    }

    /// Writes the report to `path` as RON.
    pub fn write(&self, path: &std::path::Path) -> std::io::Result<()> {
        let text = ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default())
            .map_err(std::io::Error::other)?;
        std::fs::write(path, text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn screen() -> egui::Rect {
        egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(1280.0, 720.0))
    }

    #[test]
    fn panels_stack_down_their_side_then_take_the_other() {
        let size = egui::vec2(300.0, 250.0);
        let first = free_place(screen(), size, Side::Left, &[]);
        assert_eq!(first, egui::pos2(MARGIN, TOP));
        let placed = [egui::Rect::from_min_size(first, size)];
        let second = free_place(screen(), size, Side::Left, &placed);
        assert_eq!(second, egui::pos2(MARGIN, TOP + 250.0 + MARGIN));
        // A third does not fit below the second on a 720-point screen.
        let placed = [placed[0], egui::Rect::from_min_size(second, size)];
        let third = free_place(screen(), size, Side::Left, &placed);
        assert_eq!(third, egui::pos2(1280.0 - MARGIN - 300.0, TOP));
        for rect in placed {
            assert!(!rect.intersects(egui::Rect::from_min_size(third, size)));
        }
    }

    #[test]
    fn a_panel_taller_than_the_screen_starts_at_the_top_of_its_side() {
        let tall = egui::vec2(300.0, 5000.0);
        assert_eq!(
            free_place(screen(), tall, Side::Right, &[]),
            egui::pos2(1280.0 - MARGIN - 300.0, TOP)
        );
    }
}
