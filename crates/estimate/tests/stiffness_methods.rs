//! Every registered stiffness method against hand-solved hops: an analytic SLIP stance (a mass
//! on a linear spring under gravity) and an analytic half-sine force; and the registry's
//! contract (names, columns, citations, assumptions, reasons for missing values).

use estimate::stiffness::{ByMethod, Hop, Unavailable, METHODS};
use std::f64::consts::PI;

const RATE_HZ: f64 = 5000.0;
const G: f64 = 9.81;

/// A SLIP stance: y(0) = l0, ẏ(0) = −v; u = y − y_eq = u0 cos ωt − (v/ω) sin ωt with
/// y_eq = l0 − m g / k, u0 = m g / k, ω = √(k/m); the contact ends when u = u0 again, at
/// t_c = (2π − 2φ)/ω, φ = atan2(v/ω, u0). F = k (l0 − y).
struct Slip {
    k: f64,
    m: f64,
    t_c: f64,
    t_f: f64,
    y: Vec<f64>,
    f: Vec<f64>,
}

fn slip(k: f64, m: f64, v: f64) -> Slip {
    let (l0, w, u0) = (1.0, (k / m).sqrt(), m * G / k);
    let phi = (v / w).atan2(u0);
    let t_c = (2.0 * PI - 2.0 * phi) / w;
    let n = (t_c * RATE_HZ).floor() as usize;
    let y: Vec<f64> = (0..=n)
        .map(|i| i as f64 / RATE_HZ)
        .map(|t| l0 - u0 + u0 * (w * t).cos() - v / w * (w * t).sin())
        .collect();
    let f = y.iter().map(|y| k * (l0 - y)).collect();
    Slip {
        k,
        m,
        t_c,
        t_f: 2.0 * v / G,
        y,
        f,
    }
}

fn hop<'a>(s: &'a Slip, com: Option<&'a [f64]>) -> Hop<'a> {
    Hop {
        contact_time_s: s.t_c,
        flight_time_s: Some(s.t_f),
        mass_kg: s.m,
        gravity_m_s2: G,
        rate_hz: RATE_HZ,
        vertical_force_n: &s.f,
        com_height_m: com,
        leg_length_m: &s.y,
        leg_force_n: &s.f,
        profile_mean_k_n_per_m: Some(s.k),
    }
}

fn value(by: &ByMethod, name: &str) -> f64 {
    let k = METHODS.iter().position(|m| m.name() == name).unwrap();
    by.k_n_per_m[k].unwrap_or_else(|| panic!("{name}: {}", by.why_not[k]))
}

#[test]
fn a_linear_spring_is_read_by_every_spring_method_and_the_time_formulas_as_solved() {
    let s = slip(20_000.0, 70.0, 1.0);
    let by = ByMethod::of(&hop(&s, Some(&s.y)));
    // The peak and slope methods read a linear spring exactly, up to sampling (0.2 ms).
    for name in [
        "vertical_force",
        "vertical_com",
        "leg_peak",
        "slope_compression",
        "slope_stance",
        "riese_mean",
    ] {
        let k = value(&by, name);
        assert!((k / s.k - 1.0).abs() < 2e-3, "{name}: {k} vs {}", s.k);
    }
    // The time formulas by hand: natural frequency m (π/t_c)², Dalleau's
    // m π (t_f + t_c) / (t_c² ((t_f + t_c)/π − t_c/4)); the sine-wave model is the same
    // expression written through F_max and Δy.
    let (tc, tf, m) = (s.t_c, s.t_f, s.m);
    let natural = m * (PI / tc).powi(2);
    let dalleau = m * PI * (tf + tc) / (tc * tc * ((tf + tc) / PI - tc / 4.0));
    assert!((value(&by, "natural_frequency") / natural - 1.0).abs() < 1e-12);
    assert!((value(&by, "dalleau") / dalleau - 1.0).abs() < 1e-12);
    assert!(
        (value(&by, "sine_wave") / dalleau - 1.0).abs() < 1e-12,
        "sine wave ≡ Dalleau"
    );
    // A SLIP stance under gravity lasts longer than half a spring period: the natural
    // frequency reads low (here by the measured ~40 %).
    assert!(natural < 0.8 * s.k, "{natural} vs {}", s.k);
    let spread = by.spread_fraction().unwrap();
    assert!(
        spread > 0.3,
        "the natural frequency's bias shows as spread: {spread}"
    );
}

#[test]
fn a_half_sine_force_gives_the_sine_wave_model_by_double_integration() {
    // F = F_max sin(π t / t_c) with its impulse carrying the body through t_c + t_f:
    // F_max = m g π (t_c + t_f) / (2 t_c), the sine-wave model's own force; the force-only
    // vertical stiffness (double integral) must then equal the model's F_max / Δy.
    let (m, tc, tf) = (75.0, 0.25, 0.2);
    let f_max = m * G * PI * (tc + tf) / (2.0 * tc);
    let n = (tc * RATE_HZ).round() as usize;
    let f: Vec<f64> = (0..=n)
        .map(|i| f_max * (PI * i as f64 / n as f64).sin())
        .collect();
    let flat = vec![1.0; f.len()];
    let h = Hop {
        contact_time_s: tc,
        flight_time_s: Some(tf),
        mass_kg: m,
        gravity_m_s2: G,
        rate_hz: n as f64 / tc,
        vertical_force_n: &f,
        com_height_m: None,
        leg_length_m: &flat,
        leg_force_n: &f,
        profile_mean_k_n_per_m: None,
    };
    let by = ByMethod::of(&h);
    let (integrated, model) = (value(&by, "vertical_force"), value(&by, "sine_wave"));
    assert!(
        (integrated / model - 1.0).abs() < 1e-4,
        "{integrated} vs {model}"
    );
    // What the hop lacks is named.
    let at = |name: &str| METHODS.iter().position(|m| m.name() == name).unwrap();
    assert_eq!(by.k_n_per_m[at("vertical_com")], None);
    assert_eq!(
        by.why_not[at("vertical_com")],
        Unavailable::NoCom.to_string()
    );
    assert_eq!(
        by.why_not[at("riese_mean")],
        Unavailable::NoProfile.to_string()
    );
    assert_eq!(by.why_not[at("leg_peak")], "no leg compression");
    let no_flight = ByMethod::of(&Hop {
        flight_time_s: None,
        ..h
    });
    assert_eq!(
        no_flight.why_not[at("dalleau")],
        Unavailable::NoFlight.to_string()
    );
}

#[test]
fn every_registered_method_states_its_column_source_and_assumption() {
    let mut names: Vec<&str> = METHODS.iter().map(|m| m.name()).collect();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), METHODS.len(), "unique names");
    assert!(METHODS.len() >= 8);
    for m in METHODS.iter() {
        assert_eq!(m.column(), format!("k_{}_n_per_m", m.name()));
        assert!(
            m.cites().len() > 10 && m.assumes().len() > 10,
            "{}",
            m.name()
        );
    }
}
