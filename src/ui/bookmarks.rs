//! The bookmarks panel: the current view saved under a name, the saved
//! ones listed, and a click flies back to one. They are kept in the
//! settings file, written as soon as they change.

use bevy_ecs::prelude::*;
use orrery_systems::view::ViewSpec;

use super::dock::{self, Side};
use super::{AppInfo, UiState, save_settings};
use crate::settings::{Bookmark, SettingsError};

/// What the user asked of the list this frame.
enum Action {
    Save(String),
    Go(usize),
    Delete(usize),
}

pub(super) fn window(ctx: &egui::Context, world: &mut World, state: &mut UiState) {
    let mut open = state.bookmarks_open;
    let mut action = None;
    dock::window(ctx, "Bookmarks", Side::Right, &mut open).show(ctx, |ui| {
        ui.horizontal(|ui| {
            ui.add(
                egui::TextEdit::singleline(&mut state.bookmark_name)
                    .hint_text("name")
                    .desired_width(140.0),
            );
            let name = state.bookmark_name.trim();
            if ui
                .add_enabled(!name.is_empty(), egui::Button::new("Save view"))
                .on_hover_text("keep the camera, light and time under this name")
                .clicked()
            {
                action = Some(Action::Save(name.to_owned()));
            }
        });
        if state.bookmarks.is_empty() {
            ui.weak("No bookmarks yet.");
        }
        for (index, bookmark) in state.bookmarks.iter().enumerate() {
            ui.horizontal(|ui| {
                if ui
                    .button(&bookmark.name)
                    .on_hover_text(format!("fly to this view of {}", bookmark.view.focus))
                    .clicked()
                {
                    action = Some(Action::Go(index));
                }
                if ui
                    .small_button("Delete")
                    .on_hover_text(format!("forget {}", bookmark.name))
                    .clicked()
                {
                    action = Some(Action::Delete(index));
                }
            });
        }
    });
    state.bookmarks_open = open;
    let Some(action) = action else {
        return;
    };
    let news = match action {
        Action::Save(name) => match ViewSpec::capture(world) {
            Ok(view) => {
                let news = format!("bookmarked {name}");
                match state.bookmarks.iter_mut().find(|b| b.name == name) {
                    Some(same) => same.view = view,
                    None => state.bookmarks.push(Bookmark { name, view }),
                }
                state.bookmark_name.clear();
                saved(save_settings(state, world), news)
            }
            Err(error) => format!("cannot bookmark this view: {error}"),
        },
        Action::Go(index) => {
            let bookmark = &state.bookmarks[index];
            match bookmark.view.fly(world) {
                Ok(()) => format!("flying to {}", bookmark.name),
                Err(error) => format!("cannot fly to {}: {error}", bookmark.name),
            }
        }
        Action::Delete(index) => {
            let gone = state.bookmarks.remove(index);
            let news = format!("deleted the bookmark {}", gone.name);
            saved(save_settings(state, world), news)
        }
    };
    if let Some(mut info) = world.get_resource_mut::<AppInfo>() {
        info.status = Some(news);
    }
}

/// `news`, or why the settings that keep it could not be written.
fn saved(result: Result<(), SettingsError>, news: String) -> String {
    match result {
        Ok(()) => news,
        Err(error) => format!("{news}, but {error}"),
    }
}
