//! Every order of scattering per vertex: its single part is `scatter`'s,
//! its higher orders converge to their brute-force quadrature, it is finite
//! and non-negative everywhere, and it is scored against the path tracer.

use glam::Vec3;
use orrery_systems::atmosphere::accuracy::{
    ErrorStats, all_orders_errors, presets, standard_views, traced_noise, traced_views,
};
use orrery_systems::atmosphere::{
    Atmosphere, InstructionSet, MultipleScatteringTable, OpticalDepthTable, Scattering, scatter,
    scatter_all_orders, scatter_all_orders_many, scatter_all_orders_reference, sky_irradiance,
    trace_sky_irradiance,
};

const BRIGHT_GROUND: Vec3 = Vec3::splat(0.3);

fn tables(atmosphere: &Atmosphere, albedo: Vec3) -> (OpticalDepthTable, MultipleScatteringTable) {
    (
        OpticalDepthTable::new(atmosphere).expect("preset"),
        MultipleScatteringTable::new(atmosphere, albedo).expect("preset"),
    )
}

#[test]
fn the_single_part_is_exactly_scatter_s() {
    let atmosphere = Atmosphere::earth();
    let (table, ms) = tables(&atmosphere, BRIGHT_GROUND);
    for view in standard_views(&atmosphere, 4) {
        for &vertex in &view.vertices {
            let single = scatter(&atmosphere, &table, view.camera, vertex, view.to_light, 8);
            let all = scatter_all_orders(
                &atmosphere,
                &table,
                &ms,
                view.camera,
                vertex,
                view.to_light,
                8,
            );
            assert_eq!(
                (all.rayleigh, all.mie, all.transmittance),
                (single.rayleigh, single.mie, single.transmittance),
            );
            assert_eq!(single.multiple, Vec3::ZERO);
        }
    }
}

/// A batch whose lanes all miss the planet's shadow shares its nodes between
/// the orders; one with a lane in the shadow integrates the higher orders
/// on nodes of their own. Either way a vertex gets the same colour to the
/// bit, alone or among any neighbours, on every instruction set.
#[test]
fn a_vertex_alone_equals_its_batch_whatever_its_neighbours() {
    for (name, atmosphere) in presets() {
        let (table, ms) = tables(&atmosphere, BRIGHT_GROUND);
        for view in standard_views(&atmosphere, 12) {
            for set in InstructionSet::supported() {
                set.limit(|| {
                    let mut many = vec![Scattering::NONE; view.vertices.len()];
                    scatter_all_orders_many(
                        &atmosphere,
                        &table,
                        &ms,
                        view.camera,
                        view.to_light,
                        4,
                        &view.vertices,
                        &mut many,
                    );
                    for (&vertex, batched) in view.vertices.iter().zip(&many) {
                        let alone = scatter_all_orders(
                            &atmosphere,
                            &table,
                            &ms,
                            view.camera,
                            vertex,
                            view.to_light,
                            4,
                        );
                        assert_eq!(&alone, batched, "{name}, {set:?}, vertex {vertex}");
                    }
                });
            }
        }
    }
}

/// Relative errors of the higher orders at `samples` against their
/// reference, per channel where the reference carries at least a thousandth
/// of the median.
fn higher_order_errors(
    atmosphere: &Atmosphere,
    table: &OpticalDepthTable,
    ms: &MultipleScatteringTable,
    views: &[(Vec3, Vec3, Vec<Vec3>, Vec<Vec3>)],
    samples: u32,
) -> ErrorStats {
    let mut references: Vec<f32> = views
        .iter()
        .flat_map(|(.., reference)| reference.iter().flat_map(|r| r.to_array()))
        .collect();
    references.sort_by(f32::total_cmp);
    let floor = 1e-3 * references[references.len() / 2];
    let mut errors = Vec::new();
    for (camera, to_light, vertices, reference) in views {
        let mut out = vec![Scattering::NONE; vertices.len()];
        scatter_all_orders_many(
            atmosphere, table, ms, *camera, *to_light, samples, vertices, &mut out,
        );
        for (got, want) in out.iter().zip(reference) {
            for c in 0..3 {
                if want[c] > floor {
                    errors.push((got.multiple[c] - want[c]).abs() / want[c]);
                }
            }
        }
    }
    ErrorStats::of(errors)
}

/// The quadrature of the higher orders along the view segment, against the
/// same field integrated on the reference's fine nodes: it converges with
/// the samples, and at 16 it adds little to the table's own error. Titan's
/// deep haze is the worst: at 16 samples its 99th percentile is near 5 %;
/// at 4 it is near 80 %, where so few nodes meet a field whose two-term
/// expansion changes sign along the view and the sum is cut at zero.
#[test]
fn the_higher_orders_converge_to_their_reference() {
    for (name, atmosphere) in presets() {
        let (table, ms) = tables(&atmosphere, BRIGHT_GROUND);
        let views: Vec<_> = standard_views(&atmosphere, 4)
            .into_iter()
            .map(|view| {
                let reference = view
                    .vertices
                    .iter()
                    .map(|&vertex| {
                        scatter_all_orders_reference(
                            &atmosphere,
                            &ms,
                            view.camera,
                            vertex,
                            view.to_light,
                        )
                        .multiple
                    })
                    .collect();
                (view.camera, view.to_light, view.vertices, reference)
            })
            .collect();
        let [few, sixteen, many] = [4, 16, 64]
            .map(|samples| higher_order_errors(&atmosphere, &table, &ms, &views, samples));
        println!("{name}: 4 samples {few:?}, 16 {sixteen:?}, 64 {many:?}");
        assert!(
            sixteen.median <= 0.01 && sixteen.p99 <= 0.06,
            "{name} at 16 samples: {sixteen:?}"
        );
        // Titan's deep haze is the exception at 4 samples (see above).
        if name != "Titan-like" {
            assert!(few.p99 <= 0.3, "{name} at 4 samples: {few:?}");
        }
        assert!(
            few.median <= 0.03 && sixteen.p99 <= few.p99.max(1e-3),
            "{name}: 16 samples {sixteen:?} no better than 4 {few:?}"
        );
        assert!(
            many.p99 <= sixteen.p99.max(1e-3),
            "{name}: 64 samples {many:?} no better than 16 {sixteen:?}"
        );
    }
}

#[test]
fn every_order_is_finite_and_non_negative_on_every_preset() {
    for (name, atmosphere) in presets() {
        for albedo in [Vec3::ZERO, BRIGHT_GROUND] {
            let (table, ms) = tables(&atmosphere, albedo);
            for view in standard_views(&atmosphere, 6) {
                let mut out = vec![Scattering::NONE; view.vertices.len()];
                scatter_all_orders_many(
                    &atmosphere,
                    &table,
                    &ms,
                    view.camera,
                    view.to_light,
                    4,
                    &view.vertices,
                    &mut out,
                );
                for s in &out {
                    for value in [s.rayleigh, s.mie, s.transmittance, s.multiple] {
                        assert!(
                            value.is_finite() && value.min_element() >= 0.0,
                            "{name}, albedo {albedo}: {s:?}"
                        );
                    }
                }
                let sky = sky_irradiance(&atmosphere, &table, &ms, view.camera, view.to_light);
                assert!(
                    sky.is_finite() && sky.min_element() >= 0.0,
                    "{name}: sky {sky}"
                );
            }
        }
    }
}

/// The total radiance of the thin atmospheres against the path tracer, over
/// the standard views and both grounds: within the targets (1.5 %
/// median, 4 % at the 90th percentile at 16 samples) plus the tracer's own
/// noise at the same quantile.
#[test]
fn thin_atmospheres_meet_the_targets_against_the_path_tracer() {
    for (name, atmosphere) in presets().into_iter().take(2) {
        let table = OpticalDepthTable::new(&atmosphere).expect("preset");
        for albedo in [Vec3::ZERO, BRIGHT_GROUND] {
            let ms = MultipleScatteringTable::new(&atmosphere, albedo).expect("preset");
            let views = traced_views(&atmosphere, albedo, 6, 1000);
            let noise = traced_noise(&views);
            for (samples, scale) in [(16, 1.0), (4, 1.5)] {
                let errors = all_orders_errors(&atmosphere, &table, &ms, samples, &views);
                println!("{name}, albedo {albedo}, {samples} samples: {errors:?}, noise {noise:?}");
                assert!(
                    errors.median <= 0.015 * scale + noise.median
                        && errors.p90 <= 0.04 * scale + noise.p90,
                    "{name}, albedo {albedo}, {samples} samples: {errors:?}, noise {noise:?}"
                );
            }
        }
    }
}

/// The sky's light on the Earth's ground against the path tracer, from the
/// sun overhead down to a low sun: within 2 % (the target) and three
/// standard errors of the tracer.
#[test]
fn the_earth_s_sky_irradiance_matches_the_path_tracer() {
    let atmosphere = Atmosphere::earth();
    let (table, ms) = tables(&atmosphere, BRIGHT_GROUND);
    let ground = Vec3::Z * (atmosphere.planet_radius + 1.0);
    for mu in [1.0f32, 0.5, 0.2] {
        let to_light = Vec3::new((1.0 - mu * mu).sqrt(), 0.0, mu);
        let got = sky_irradiance(&atmosphere, &table, &ms, ground, to_light);
        let (want, error) =
            trace_sky_irradiance(&atmosphere, BRIGHT_GROUND, ground, to_light, 4000, 5);
        let allowed = 0.02 * want + 3.0 * error;
        assert!(
            (got - want).abs().cmple(allowed).all(),
            "sun at cosine {mu}: {got} vs traced {want} ± {error}"
        );
    }
}
