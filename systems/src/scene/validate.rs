//! What a parsed scene must satisfy beyond its schema, and where in the
//! text a problem lies.

use std::collections::HashMap;

use super::schema::{OrbitSpec, Scene};
use super::text::{body_span, find_word, line_column};
use crate::atmosphere::parameter;

impl Scene {
    /// Finds what is wrong with a parsed scene, if anything.
    pub(super) fn check(&self) -> Result<(), Problem> {
        let problem = |body: usize, field: &str, message: String| Problem {
            body,
            field: field.to_string(),
            message,
        };
        if !(self.distance_scale.is_finite() && self.distance_scale > 0.0) {
            return Err(Problem {
                body: usize::MAX,
                field: "distance_scale".into(),
                message: format!(
                    "distance_scale is {}, but must be positive",
                    self.distance_scale
                ),
            });
        }
        let mut index: HashMap<&str, usize> = HashMap::new();
        for (i, body) in self.bodies.iter().enumerate() {
            if index.insert(body.name.as_str(), i).is_some() {
                return Err(problem(
                    i,
                    "name",
                    format!("two bodies are named \"{}\"", body.name),
                ));
            }
        }
        if !self.bodies.iter().any(|b| b.star.is_some()) {
            return Err(Problem {
                body: usize::MAX,
                field: "bodies".into(),
                message: "the scene has no star to light it; give one body a `star`".into(),
            });
        }
        for (i, body) in self.bodies.iter().enumerate() {
            let name = &body.name;
            if !(body.radius_m.is_finite() && body.radius_m > 0.0) {
                return Err(problem(
                    i,
                    "radius_m",
                    format!(
                        "{name}: radius_m is {}, but must be positive",
                        body.radius_m
                    ),
                ));
            }
            if body.albedo.iter().any(|a| !(0.0..=1.0).contains(a)) {
                return Err(problem(
                    i,
                    "albedo",
                    format!("{name}: albedo components must lie in [0, 1]"),
                ));
            }
            match (&body.parent, &body.orbit) {
                (Some(parent), Some(orbit)) => {
                    if !index.contains_key(parent.as_str()) {
                        return Err(problem(
                            i,
                            "parent",
                            format!("{name}: unknown parent \"{parent}\""),
                        ));
                    }
                    check_orbit(orbit)
                        .map_err(|(field, m)| problem(i, field, format!("{name}: {m}")))?;
                }
                (Some(_), None) => {
                    return Err(problem(
                        i,
                        "parent",
                        format!("{name}: has a parent but no orbit around it"),
                    ));
                }
                (None, Some(_)) => {
                    return Err(problem(
                        i,
                        "orbit",
                        format!("{name}: has an orbit but no parent to orbit"),
                    ));
                }
                (None, None) => {}
            }
            if let Some(spin) = &body.spin
                && !(spin.period_hours.is_finite() && spin.period_hours != 0.0)
            {
                return Err(problem(
                    i,
                    "period_hours",
                    format!("{name}: spin period_hours must be non-zero"),
                ));
            }
            if let Some(star) = &body.star {
                if !(star.temperature_k.is_finite() && star.temperature_k > 0.0) {
                    return Err(problem(
                        i,
                        "temperature_k",
                        format!("{name}: temperature_k must be positive"),
                    ));
                }
                if !(star.luminosity_suns.is_finite() && star.luminosity_suns > 0.0) {
                    return Err(problem(
                        i,
                        "luminosity_suns",
                        format!("{name}: luminosity_suns must be positive"),
                    ));
                }
                if body.atmosphere.is_some() {
                    return Err(problem(
                        i,
                        "atmosphere",
                        format!("{name}: a star cannot have an atmosphere"),
                    ));
                }
            }
            if let Some(spec) = &body.atmosphere
                && let Err(error) = spec.atmosphere(body.radius_m as f32).validate()
            {
                let field = parameter(error.field).map_or(error.field, |p| p.scene_key);
                let message = format!(
                    "{name}: atmosphere `{field}` is {}, but must be {}",
                    error.value, error.allowed
                );
                return Err(problem(i, field, message));
            }
            if body.albedo_map.is_some() && body.star.is_some() {
                return Err(problem(
                    i,
                    "albedo_map",
                    format!("{name}: a star cannot have an albedo map"),
                ));
            }
            if let Some(spec) = &body.surface {
                if body.star.is_some() {
                    return Err(problem(
                        i,
                        "surface",
                        format!("{name}: a star cannot have a surface"),
                    ));
                }
                if let Err(error) = spec.validate() {
                    let message = format!(
                        "{name}: surface `{}` is {}, but must be {}",
                        error.field, error.value, error.allowed
                    );
                    return Err(problem(i, error.field, message));
                }
            }
        }
        // Following parents from any body must end at a root; a walk longer
        // than the number of bodies has gone round a cycle.
        for (i, body) in self.bodies.iter().enumerate() {
            let mut current = body;
            for _ in 0..=self.bodies.len() {
                let Some(parent) = &current.parent else { break };
                current = &self.bodies[index[parent.as_str()]];
                if current.name == body.name {
                    return Err(problem(
                        i,
                        "parent",
                        format!("{}: its orbit's parents form a cycle", body.name),
                    ));
                }
            }
        }
        Ok(())
    }
}

fn check_orbit(orbit: &OrbitSpec) -> Result<(), (&'static str, String)> {
    if !(orbit.semi_major_axis_m.is_finite() && orbit.semi_major_axis_m > 0.0) {
        return Err((
            "semi_major_axis_m",
            "semi_major_axis_m must be positive".into(),
        ));
    }
    if !(0.0..1.0).contains(&orbit.eccentricity) {
        return Err((
            "eccentricity",
            format!(
                "eccentricity is {}, but must lie in [0, 1)",
                orbit.eccentricity
            ),
        ));
    }
    if !(orbit.period_days.is_finite() && orbit.period_days > 0.0) {
        return Err(("period_days", "period_days must be positive".into()));
    }
    let angles = [
        orbit.inclination_deg,
        orbit.ascending_node_deg,
        orbit.periapsis_deg,
        orbit.phase_deg,
    ];
    if angles.iter().any(|a| !a.is_finite()) {
        return Err(("orbit", "orbit angles must be finite".into()));
    }
    Ok(())
}

/// A problem found after parsing: which body (or `usize::MAX` for the scene
/// itself) and which field.
pub(super) struct Problem {
    body: usize,
    field: String,
    pub(super) message: String,
}

impl Problem {
    pub(super) fn new(body: usize, field: &str, message: String) -> Problem {
        Problem {
            body,
            field: field.to_string(),
            message,
        }
    }

    /// 1-based line and column of the problem's field in `source`: the first
    /// occurrence of the field name inside the body's entry, else the
    /// body's name, else the start of the file.
    pub(super) fn locate(&self, source: &str, scene: &Scene) -> (usize, usize) {
        let offset = match body_span(source, scene, self.body) {
            Some((start, end)) => {
                find_word(&source[start..end], &self.field).map_or(start, |i| start + i)
            }
            None => find_word(source, &self.field).unwrap_or(0),
        };
        line_column(source, offset)
    }
}
