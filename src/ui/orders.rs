//! The choice between single scattering and every order, as the Light
//! panel and the compare window offer it.

use orrery_systems::tables::Orders;

/// What `orders` draws, in words, for a label.
pub fn describe(orders: Orders) -> &'static str {
    match orders {
        Orders::Single => "single scattering",
        Orders::All => "every order of scattering",
    }
}

/// What choosing `orders` means, for its tooltip.
fn explain(orders: Orders) -> &'static str {
    match orders {
        Orders::Single => "light scattered once, as O'Neil's method has it",
        Orders::All => "light scattered any number of times, and the sky's light on the ground",
    }
}

/// A radio button per choice, side by side, named as on the command line
/// (`--orders single|all`), setting `orders`.
pub fn radio_buttons(ui: &mut egui::Ui, orders: &mut Orders) {
    ui.horizontal(|ui| {
        for choice in [Orders::Single, Orders::All] {
            ui.radio_value(orders, choice, choice.name())
                .on_hover_text(explain(choice));
        }
    });
}
