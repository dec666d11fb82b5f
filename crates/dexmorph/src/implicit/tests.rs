//! Implicit solids against closed forms, dense sampling and hand-composed maps.

use std::f64::consts::PI;

use proptest::prelude::*;

use super::interval::{Dual, Iv};
use super::parse::parse_expression;
use super::tape::RayTape;
use super::*;

fn volume(grid: &DexelGrid) -> f64 {
    let d = grid.frame().delta();
    grid.depths().chunks(2).map(|p| f64::from(p[1] - p[0])).sum::<f64>() * d * d
}

fn sampled(solid: &Implicit, direction: Vec3, delta: f64) -> (DexelGrid, ImplicitReport) {
    let frame = Frame::covering(&solid.bbox(), direction, delta, delta).unwrap();
    solid.sample(&frame, &Progress::new()).unwrap()
}

fn close(got: f64, want: f64, rel: f64) {
    assert!((got - want).abs() <= rel * want, "{got} against {want} (rel {rel})");
}

#[test]
fn primitives_have_their_closed_form_volumes() {
    let oblique = [0.3, -0.5, 0.8];
    let cases = [
        (Primitive::Sphere { center: [0.1, 0.2, 0.3], radius: 1.0 }, 4.0 / 3.0 * PI),
        (
            Primitive::Torus { center: [0.0; 3], axis: [1.0, 1.0, 0.5], major: 1.0, minor: 0.3 },
            2.0 * PI * PI * 0.09,
        ),
        (Primitive::Cylinder { base: [0.0; 3], top: [0.5, 1.0, 1.5], radius: 0.5 }, {
            let h = (0.25f64 + 1.0 + 2.25).sqrt();
            PI * 0.25 * h
        }),
        (Primitive::Cone { base: [0.0; 3], apex: [1.0, -0.5, 1.0], radius: 0.7 }, {
            PI * 0.49 * 1.5 / 3.0
        }),
        (Primitive::RoundedBox { min: [0.0; 3], max: [2.0, 1.0, 1.5], radius: 0.25 }, {
            let (a, b, c, r) = (1.5, 0.5, 1.0, 0.25);
            a * b * c
                + 2.0 * r * (a * b + b * c + a * c)
                + PI * r * r * (a + b + c)
                + 4.0 / 3.0 * PI * r * r * r
        }),
    ];
    for (p, want) in cases {
        let solid = Implicit::primitive(p).unwrap();
        for direction in [[0.0, 0.0, 1.0], oblique] {
            let (grid, report) = sampled(&solid, direction, 0.02);
            close(volume(&grid), want, 4e-3);
            assert_eq!(report.min_feature, 0.02 / 64.0);
            assert!(report.evaluations > 0);
        }
    }
}

#[test]
fn a_lattice_box_is_exact() {
    let solid =
        Implicit::primitive(Primitive::Box { min: [0.0; 3], max: [2.0, 1.0, 1.5] }).unwrap();
    for axis in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] {
        let (grid, _) = sampled(&solid, axis, 0.125);
        assert_eq!(volume(&grid), 3.0);
    }
}

#[test]
fn bounding_boxes_are_exact() {
    let t = Implicit::primitive(Primitive::Torus {
        center: [1.0, 2.0, 3.0],
        axis: [0.0, 0.0, 2.0],
        major: 2.0,
        minor: 0.5,
    })
    .unwrap();
    assert_eq!(t.bbox(), Aabb { min: [-1.5, -0.5, 2.5], max: [3.5, 4.5, 3.5] });
    let c =
        Implicit::primitive(Primitive::Cone { base: [0.0; 3], apex: [0.0, 3.0, 0.0], radius: 1.0 })
            .unwrap();
    assert_eq!(c.bbox(), Aabb { min: [-1.0, 0.0, -1.0], max: [1.0, 3.0, 1.0] });
    let y = Implicit::primitive(Primitive::Cylinder {
        base: [0.0; 3],
        top: [1.0, 0.0, 0.0],
        radius: 0.5,
    })
    .unwrap();
    assert_eq!(y.bbox(), Aabb { min: [0.0, -0.5, -0.5], max: [1.0, 0.5, 0.5] });
}

#[test]
fn tpms_over_whole_periods_fill_half_the_box() {
    let bbox = Aabb { min: [0.0; 3], max: [2.0; 3] };
    for kind in [Tpms::Gyroid, Tpms::SchwarzP, Tpms::SchwarzD] {
        let solid = Implicit::tpms(kind, 1.0, [0.0; 3], 0.0, bbox).unwrap();
        let (grid, report) = sampled(&solid, [0.0, 0.0, 1.0], 0.05);
        close(volume(&grid), 4.0, 5e-3);
        // Schwarz D holds straight lines, and some rays run along them (f = 0 to rounding):
        // unresolved, as they should be.
        assert_eq!(report.unresolved_spans == 0, kind != Tpms::SchwarzD, "{}", kind.as_str());
    }
    // The level moves the surface: more inside for a higher level.
    let low = Implicit::tpms(Tpms::Gyroid, 1.0, [0.0; 3], -0.5, bbox).unwrap();
    assert!(volume(&sampled(&low, [0.0, 0.0, 1.0], 0.05).0) < 3.0);
    let lid = Implicit::tpms(Tpms::Lidinoid, 1.0, [10.0, 20.0, 30.0], 0.0, bbox).unwrap();
    let v = volume(&sampled(&lid, [0.0, 0.0, 1.0], 0.05).0);
    assert!(v > 0.5 && v < 7.5, "{v}");
}

#[test]
fn tpms_names_round_trip() {
    for kind in Tpms::ALL {
        assert_eq!(kind.as_str().parse::<Tpms>().unwrap(), kind);
    }
    let e = "gyroids".parse::<Tpms>().unwrap_err().to_string();
    assert!(e.contains("one of gyroid, schwarz-p, schwarz-d, lidinoid"), "{e}");
}

/// Checks every ray of `solid` in `frame` against dense samples at 1/64 of the spacing:
/// each sample's membership by the grid is its point value's, except within `slack` of an
/// endpoint.
fn matches_dense(solid: &Implicit, frame: &Frame, slack: f64) {
    let (grid, report) = solid.sample(frame, &Progress::new()).unwrap();
    assert_eq!(report.unresolved_spans, 0);
    let [lo, hi] = grid.domain().map(f64::from);
    let h = frame.delta() / 64.0;
    let local = solid.local_box;
    let mut checked = 0;
    for j in 0..frame.nw() {
        for i in 0..frame.nu() {
            let ray = grid.ray(j * frame.nu() + i);
            let mut t = lo + 0.5 * h;
            while t < hi {
                let p = frame.point(i, j, t);
                let m = &solid.to_local;
                let q = [0, 1, 2].map(|r| (0..3).map(|k| m[r][k] * p[k]).sum::<f64>() + m[r][3]);
                let in_box = (0..3).all(|k| q[k] >= local.min[k] && q[k] <= local.max[k]);
                let dense = in_box && solid.value(p) <= 0.0;
                let near = ray.iter().any(|&e| (f64::from(e) - t).abs() <= slack);
                let by_grid = ray.chunks(2).any(|p| f64::from(p[0]) <= t && t <= f64::from(p[1]));
                assert!(near || dense == by_grid, "ray ({i}, {j}) at depth {t}: {ray:?}");
                checked += 1;
                t += h;
            }
        }
    }
    assert!(checked > 100_000);
}

#[test]
fn no_crossing_of_thin_sheets_is_missed() {
    // Sheets about 0.03 thick (a third of the ray spacing) around a gyroid, and thin rods.
    let bbox = Aabb { min: [-1.0; 3], max: [1.0; 3] };
    let text = "abs(sin(4*x)*cos(4*y) + sin(4*y)*cos(4*z) + sin(4*z)*cos(4*x)) - 0.06";
    let sheets = Implicit::expression(text, bbox).unwrap();
    let rods =
        Implicit::expression("min(sqrt(x^2 + y^2), sqrt((y - 0.3)^2 + z^2)) - 0.02", bbox).unwrap();
    for solid in [sheets, rods] {
        for direction in [[0.0, 0.0, 1.0], [0.2, 0.9, -0.3]] {
            let frame = Frame::covering(&solid.bbox(), direction, 0.1, 0.0).unwrap();
            matches_dense(&solid, &frame, 1e-5);
        }
    }
}

fn same_grids(a: &DexelGrid, b: &DexelGrid, tol: f32) {
    assert_eq!(a.offsets(), b.offsets());
    for (x, y) in a.depths().iter().zip(b.depths()) {
        assert!((x - y).abs() <= tol, "{x} against {y}");
    }
}

#[test]
fn mapped_solids_equal_the_expressions_composed_by_hand() {
    let ball = "x^2 + y^2/4 + z^2 - 1";
    let local = Aabb { min: [-1.5, -2.5, -1.5], max: [1.5, 2.5, 1.5] };
    let solid = Implicit::expression(ball, local).unwrap();
    // A shear p -> (x + y/2, y, z + 0.3), whose inverse is (x - y/2, y, z - 0.3).
    let shear = Affine::from_rows([
        [1.0, 0.5, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.3],
        [0.0, 0.0, 0.0, 1.0],
    ])
    .unwrap();
    let by_hand = "(x - y/2)^2 + y^2/4 + (z - 0.3)^2 - 1";
    // A rotation and a translation, the inverse written out numerically.
    let rotation =
        Affine::rotate_degrees([30.0, -20.0, 45.0]).then(&Affine::translate([1.0, 2.0, 3.0]));
    let r = rotation.rows();
    let inv = |i: usize| {
        format!(
            "({:.17} * (x - 1) + {:.17} * (y - 2) + {:.17} * (z - 3))",
            r[0][i], r[1][i], r[2][i]
        )
    };
    let rotated = format!("{}^2 + {}^2/4 + {}^2 - 1", inv(0), inv(1), inv(2));
    for (map, text) in [(shear, by_hand.to_string()), (rotation, rotated)] {
        let mapped = solid.mapped(&map);
        let hand = Implicit::expression(&text, mapped.bbox()).unwrap();
        for direction in [[0.0, 0.0, 1.0], [1.0, 0.4, 0.2]] {
            let frame = Frame::covering(&mapped.bbox(), direction, 0.05, 0.05).unwrap();
            let (a, _) = mapped.sample(&frame, &Progress::new()).unwrap();
            let (b, _) = hand.sample(&frame, &Progress::new()).unwrap();
            same_grids(&a, &b, 1e-5);
            close(volume(&a), 4.0 / 3.0 * PI * 2.0, 5e-3);
        }
    }
}

#[test]
fn invalid_input_is_refused_in_one_line() {
    let bbox = Aabb { min: [0.0; 3], max: [1.0; 3] };
    let e = Implicit::expression("x^2 +* y", bbox).unwrap_err().to_string();
    assert_eq!(
        e,
        "invalid parameter: expression 'x^2 +* y': column 6: expected an operand, found '*'"
    );
    let flat = Aabb { min: [0.0; 3], max: [1.0, 0.0, 1.0] };
    assert!(Implicit::expression("x", flat).is_err());
    assert!(Implicit::tpms(Tpms::Gyroid, 0.0, [0.0; 3], 0.0, bbox).is_err());
    assert!(Implicit::primitive(Primitive::Sphere { center: [0.0; 3], radius: -1.0 }).is_err());
    let rb = Primitive::RoundedBox { min: [0.0; 3], max: [1.0; 3], radius: 0.6 };
    assert!(Implicit::primitive(rb).unwrap_err().to_string().contains("exceeds half"));
    let cyl = Primitive::Cylinder { base: [0.0; 3], top: [0.0; 3], radius: 1.0 };
    assert!(Implicit::primitive(cyl).is_err());
}

#[test]
fn sampling_is_cancelled() {
    let solid = Implicit::primitive(Primitive::Sphere { center: [0.0; 3], radius: 1.0 }).unwrap();
    let frame = Frame::covering(&solid.bbox(), [0.0, 0.0, 1.0], 0.05, 0.0).unwrap();
    let progress = Progress::new();
    progress.cancel();
    assert_eq!(solid.sample(&frame, &progress).unwrap_err(), Error::Cancelled);
}

/// Random expressions of x, y, z in the grammar.
fn expression() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        Just("x".to_string()),
        Just("y".to_string()),
        Just("z".to_string()),
        (-3.0..3.0f64).prop_map(|c| format!("({c})")),
    ];
    leaf.prop_recursive(4, 24, 2, |inner| {
        let unary = ["-", "abs", "sqrt", "sin", "cos", "tan", "exp", "log", "floor"];
        let binary = ["+", "-", "*", "/", "min", "max", "mod"];
        prop_oneof![
            (0..unary.len(), inner.clone()).prop_map(move |(k, a)| format!("{}({a})", unary[k])),
            (inner.clone(), prop_oneof![Just(2), Just(3), Just(-1)])
                .prop_map(|(a, n)| format!("({a})^{n}")),
            (0..binary.len(), inner.clone(), inner).prop_map(move |(k, a, b)| {
                let op = binary[k];
                if op.len() == 1 {
                    format!("({a}) {op} ({b})")
                } else {
                    format!("{op}({a}, {b})")
                }
            }),
        ]
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn interval_evaluation_encloses_point_evaluation(
        text in expression(),
        o in prop::array::uniform3(-2.0..2.0f64),
        d in prop::array::uniform3(-1.0..1.0f64),
        t0 in -2.0..2.0f64,
        w in 1e-6..2.0f64,
    ) {
        let tape = parse_expression(&text).unwrap();
        let mut ray = RayTape::default();
        ray.specialize(&tape, o, d);
        let t1 = t0 + w;
        let e: Dual = ray.span(t0, t1);
        let mut last: Option<(f64, f64)> = None;
        for k in 0..=16 {
            let t = if k == 16 { t1 } else { t0 + w * f64::from(k) / 16.0 };
            let f = ray.point(t);
            if f.is_nan() {
                prop_assert!(e.nan >= 1, "{text}: NaN at {t} outside {e:?}");
                last = None;
                continue;
            }
            prop_assert!(e.nan < 2, "{text}: {f} at {t} in an all-NaN span");
            prop_assert!(e.v.lo <= f && f <= e.v.hi, "{text}: {f} at {t} outside {e:?}");
            // The mean value theorem, up to the rounding of the two values.
            if let Some((s, g)) = last {
                if e.nan == 0 && e.d.lo.is_finite() && e.d.hi.is_finite() && f.is_finite() && g.is_finite() {
                    let slope = (f - g) / (t - s);
                    let noise = 1e-12 * (1.0 + f.abs() + g.abs()) / (t - s);
                    prop_assert!(
                        e.d.lo - noise <= slope && slope <= e.d.hi + noise,
                        "{text}: slope {slope} on [{s}, {t}] outside {e:?}"
                    );
                }
            }
            last = Some((t, f));
        }
    }

    #[test]
    fn block_enclosures_keep_what_does_not_vary_and_enclose_the_points(
        text in expression(),
        o in prop::array::uniform3(-2.0..2.0f64),
        w in prop::array::uniform3(1e-6..1.0f64),
        axis in 0..3usize,
        t0 in -2.0..2.0f64,
        t1 in -2.0..2.0f64,
    ) {
        let tape = parse_expression(&text).unwrap();
        let mut direction = [0.0; 3];
        direction[axis] = 1.0;
        let varying = tape.varying(direction);
        let (t0, t1) = (t0.min(t1), t0.max(t1) + 1e-6);
        let vars = |t0: f64, t1: f64| {
            [0, 1, 2].map(|k| {
                let (lo, hi) = if k == axis { (t0, t1) } else { (o[k], o[k] + w[k]) };
                Dual { v: Iv { lo, hi }, d: Iv { lo: direction[k], hi: direction[k] }, nan: 0 }
            })
        };
        let mut regs = Vec::new();
        let mut fresh = Vec::new();
        let m = 0.5 * (t0 + t1);
        tape.enclose(vars(t0, t1), &mut regs, None);
        // A depth half with only the varying registers evaluated: as if all were.
        let kept = tape.enclose(vars(m, t1), &mut regs, Some(&varying));
        let full = tape.enclose(vars(m, t1), &mut fresh, None);
        prop_assert_eq!(format!("{kept:?}"), format!("{full:?}"), "{}", text);
        for k in 0..=8 {
            let mut p = [0, 1, 2].map(|i| o[i] + w[i] * f64::from(k) / 8.0);
            p[axis] = (m + (t1 - m) * f64::from(k) / 8.0).min(t1);
            let f = tape.eval(p);
            if f.is_nan() {
                prop_assert!(full.nan >= 1, "{text}: NaN at {p:?} outside {full:?}");
            } else {
                prop_assert!(full.nan < 2, "{text}: {f} at {p:?} in an all-NaN box");
                prop_assert!(full.v.lo <= f && f <= full.v.hi, "{text}: {f} at {p:?} outside {full:?}");
            }
        }
    }
}
