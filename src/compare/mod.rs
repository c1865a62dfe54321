//! Compare mode: two to four atmospheres side by side under the same view,
//! and the table method beside the brute-force reference.
//!
//! Its state is the [`CompareState`] resource. While the compare window
//! ([`panel`]) is open with a comparison built, the window's 3D view is
//! split into the comparison's viewports ([`split`]); the controls and a
//! drag in any viewport change the shared view live. [`method`] draws the
//! table method beside the reference. The viewports' simulations are
//! `orrery_systems::compare`.

pub mod method;
mod panel;
pub mod split;

use bevy_ecs::prelude::*;
use orrery_systems::compare::{Comparison, SameView, ViewportChoice};
use orrery_systems::scene::Scene;
use orrery_systems::view::ViewSpec;

use crate::render::Pipelines;
use method::{MethodComparison, MethodViews};
pub use panel::show;

/// The scene the window opened, from which compare mode builds its
/// viewports.
#[derive(Resource, Clone)]
pub struct LoadedScene(pub Scene);

/// Compare mode's state.
#[derive(Resource)]
pub struct CompareState {
    pub open: bool,
    /// Bodies and variants chosen, in viewport order.
    pub choices: Vec<ViewportChoice>,
    /// The conditions the next comparison is built under; once one is
    /// built, a copy of its own, which the controls and drags change.
    pub same_view: SameView,
    /// The viewport whose variant the variant editor is editing.
    pub editing: Option<usize>,
    pub comparison: Option<Comparison>,
    /// Why the last change could not be made.
    pub error: Option<String>,
    pub method: Option<MethodComparison>,
    /// Whether the method comparison's pictures are new since the panel
    /// last made textures of them.
    method_redrawn: bool,
    /// The method comparison's table, reference and heatmap pictures.
    pub(super) method_textures: Vec<(&'static str, egui::TextureHandle)>,
    /// Under auto exposure, whether each viewport exposes for itself.
    pub viewport_exposure: ViewportExposure,
}

/// How compare mode's viewports are exposed under auto exposure.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ViewportExposure {
    /// Each for its own picture, so that each shows its sky well.
    #[default]
    Own,
    /// All at one exposure, metered over every viewport together, so that
    /// their brightness compares honestly.
    Shared,
}

impl Default for CompareState {
    fn default() -> Self {
        Self::with_bodies(&["Earth", "Mars", "Titan"])
    }
}

/// Mesh resolution of the viewports: the window's.
const SUBDIVISIONS: u32 = orrery_systems::mesh::DEFAULT_SUBDIVISIONS;

impl CompareState {
    /// Lets go of the method comparison's textures, which a new renderer
    /// does not have, so that the next frame makes them again from its
    /// pictures.
    pub fn forget_textures(&mut self) {
        self.method_textures.clear();
        self.method_redrawn = true;
    }

    /// Closed, with a viewport for each of `bodies` under the default
    /// view, not yet built.
    pub fn with_bodies(bodies: &[&str]) -> Self {
        Self::with_choices(bodies.iter().map(|b| ViewportChoice::of(b)).collect())
    }

    /// Closed, with `choices` for its viewports under the default view, not
    /// yet built.
    pub fn with_choices(choices: Vec<ViewportChoice>) -> Self {
        Self {
            open: false,
            choices,
            same_view: SameView::default(),
            editing: None,
            comparison: None,
            error: None,
            method: None,
            method_redrawn: false,
            method_textures: Vec::new(),
            viewport_exposure: ViewportExposure::default(),
        }
    }

    /// Builds the viewports from the choices and the shared view, or at the
    /// view the comparison it replaces was placed by, if any; keeps the
    /// previous comparison and says why when that fails.
    pub fn apply(&mut self, scene: &Scene) {
        let view = self
            .comparison
            .as_ref()
            .and_then(|c| c.placed_by().cloned());
        self.apply_at(scene, view.as_ref());
    }

    /// Builds the viewports from the choices, placed by `view`, or under
    /// the shared view for `None`; keeps the previous comparison and says
    /// why when that fails.
    pub fn apply_at(&mut self, scene: &Scene, view: Option<&ViewSpec>) {
        let built = match view {
            Some(view) => Comparison::with_view(scene, &self.choices, view, SUBDIVISIONS),
            None => Comparison::new(scene, &self.choices, self.same_view, SUBDIVISIONS),
        };
        match built {
            Ok(comparison) => {
                self.same_view = comparison.same_view;
                self.comparison = Some(comparison);
                self.method = None;
                self.error = None;
            }
            Err(error) => self.error = Some(error.to_string()),
        }
    }

    /// The comparison the window splits its view into: the built one,
    /// while the compare window is open.
    pub fn shown(&self) -> Option<&Comparison> {
        self.comparison.as_ref().filter(|_| self.open)
    }

    /// Redraws the method comparison's pictures with `views` on
    /// `pipelines`' device when its reference has moved on, while the view
    /// is the one the reference was started for; a failure becomes the
    /// error shown.
    pub fn draw_method(&mut self, pipelines: &Pipelines, views: &mut MethodViews) {
        let (Some(comparison), Some(method)) = (&self.comparison, &mut self.method) else {
            return;
        };
        // The panel shows the pictures only while open, and drops a
        // comparison whose view or orders have changed.
        if !self.open || !method.is_for(comparison) {
            return;
        }
        match method.draw(
            pipelines,
            views,
            comparison,
            method::picture_size(comparison),
        ) {
            Ok(redrawn) => self.method_redrawn |= redrawn,
            Err(error) => self.error = Some(error.to_string()),
        }
    }

    /// [`CompareState::shown`], to change.
    pub fn active(&mut self) -> Option<&mut Comparison> {
        self.comparison.as_mut().filter(|_| self.open)
    }
}
