//! Places in a scene's text: a body's entry, a field in it, a line and
//! column.

use super::schema::Scene;

/// Byte range of the `index`th body's entry in `source`, from its name to
/// the next body's name.
pub(super) fn body_span(source: &str, scene: &Scene, index: usize) -> Option<(usize, usize)> {
    let start = name_offset(source, &scene.bodies.get(index)?.name)?;
    let end = scene
        .bodies
        .get(index + 1)
        .and_then(|next| name_offset(source, &next.name))
        .filter(|&end| end > start)
        .unwrap_or(source.len());
    Some((start, end))
}

/// Byte offset of `name: "NAME"` in `source`.
fn name_offset(source: &str, name: &str) -> Option<usize> {
    let quoted = format!("\"{name}\"");
    source.match_indices(&quoted).map(|(i, _)| i).find(|&i| {
        let before = source[..i].trim_end();
        before
            .strip_suffix(':')
            .is_some_and(|b| b.trim_end().ends_with("name"))
    })
}

/// Byte offset of `word` used as a field (followed by `:`).
pub(super) fn find_word(text: &str, word: &str) -> Option<usize> {
    text.match_indices(word).map(|(i, _)| i).find(|&i| {
        let after = text[i + word.len()..].trim_start();
        let starts_word = i == 0 || !text[..i].ends_with(|c: char| c.is_alphanumeric() || c == '_');
        starts_word && after.starts_with(':')
    })
}

pub(super) fn line_column(source: &str, offset: usize) -> (usize, usize) {
    let before = &source[..offset.min(source.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}
