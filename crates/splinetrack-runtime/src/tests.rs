//! The runtime's own arithmetic, against the types it shares with the core. The tracker's rules
//! are tested in the core (`splinetrack_core::runtime`'s tests), on bundles of solved scenarios.

use nalgebra::DMatrix;

use crate::bundle::Leg;
use crate::dynamics::Dynamics;
use crate::spline::Bezier;
use crate::{
    Bundle, BundleParts, Certificate, Halfspaces, HalfspacesError, Law, LegParts, Mode, Tracker,
};

/// The tracker's evaluation of the reference (a division-free Bernstein sum) is the curve's: to
/// 10⁻¹³ of its size for every degree up to the limit of 15, in one to four dimensions, at the ends
/// and inside; and the leg's clearance is its cell's.
#[test]
fn the_runtime_evaluates_the_reference_and_the_clearance_as_the_geometry_does() {
    let mut seed = 7u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for d in 1..=4 {
        for n in 1..=15 {
            let points = DMatrix::from_fn(d, n + 1, |_, _| 10.0 * next() - 5.0);
            let segment = Bezier::new(points, 2.5).unwrap();
            let cell = Halfspaces::new(
                DMatrix::from_fn(2 * d, d, |i, j| {
                    if i % d == j {
                        if i < d {
                            1.0
                        } else {
                            -1.0
                        }
                    } else {
                        0.0
                    }
                }),
                nalgebra::DVector::from_element(2 * d, 6.0),
            )
            .unwrap();
            let leg = Leg::assemble_for_tests(segment.clone(), cell.clone(), d);
            let (mut p, mut v) = (vec![0.0; d], vec![0.0; d]);
            for tau in [0.0, 0.3, 1.25, 2.0, 2.5, 3.0] {
                leg.position_velocity(tau, &mut p, &mut v);
                let (pe, ve) = (segment.eval(tau), segment.derivative(1, tau));
                for k in 0..d {
                    assert!(
                        (p[k] - pe[k]).abs() < 1e-13 * 5.0,
                        "d {d} n {n} τ {tau}: {p:?} {pe}"
                    );
                    assert!(
                        (v[k] - ve[k]).abs() < 1e-12 * ve.amax().max(1.0),
                        "d {d} n {n} τ {tau}"
                    );
                }
                assert_eq!(leg.clearance_at(&p), cell.clearance(&p));
            }
        }
    }
}

/// The box `[0, w] × [0, h]`.
fn rectangle(w: f64, h: f64) -> Halfspaces {
    Halfspaces::new(
        DMatrix::from_row_slice(4, 2, &[1.0, 0.0, -1.0, 0.0, 0.0, 1.0, 0.0, -1.0]),
        nalgebra::DVector::from_vec(vec![w, 0.0, h, 0.0]),
    )
    .unwrap()
}

/// One straight 4 m leg through a 4 m × 2 m cell in 4 s, with the gains of `G = −γ I` for the
/// single integrator (`K_y = −γ I`, `K_0 = γ I`, `K_1 = I`): what a robot reads back from a
/// document, built without the core.
fn parts(cell: Halfspaces) -> BundleParts {
    let gamma = 2.0;
    let eye = DMatrix::<f64>::identity(2, 2);
    let law = Law::new(-&eye * gamma, &eye * gamma, eye.clone()).unwrap();
    BundleParts {
        scenario_id: "by-hand".into(),
        dynamics: Dynamics::single_integrator(2),
        certificate: Certificate::Cell,
        clearance: 0.0,
        disturbance_bound: 0.0,
        max_input: None,
        max_speed: None,
        switch_tolerance: 0.0,
        legs: vec![LegParts {
            segment: Bezier::new(DMatrix::from_row_slice(2, 2, &[0.0, 4.0, 1.0, 1.0]), 4.0)
                .unwrap(),
            law,
            gamma,
            min_rate: 0.0,
            cell,
        }],
    }
}

#[test]
fn a_bundle_read_back_without_the_core_runs_the_law() {
    let bundle = Bundle::from_parts(parts(rectangle(4.0, 2.0))).unwrap();
    let mut tracker = Tracker::start(&bundle, &[1.0, 1.5], None).unwrap();
    // the closest point of the route is (1, 1), at τ = 1
    assert!((tracker.tau() - 1.0).abs() < 1e-9);
    let mut u = [0.0; 2];
    let status = tracker.step(0.01, &[1.0, 1.5], &mut u).unwrap();
    // u = −γ (x − p) + p′ = −2 (0, 0.5) + (1, 0)
    assert!(
        (u[0] - 1.0).abs() < 1e-9 && (u[1] + 1.0).abs() < 1e-9,
        "{u:?}"
    );
    assert_eq!(status.mode, Mode::Tracking);
    assert!((status.error - 0.5).abs() < 1e-9 && (status.clearance - 0.5).abs() < 1e-12);
}

#[test]
fn a_bundle_of_a_cell_that_cannot_be_bounded_is_refused_at_the_cell() {
    // two walls in the plane: a strip, unbounded
    let strip = Halfspaces::new(
        DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, -1.0]),
        nalgebra::DVector::from_vec(vec![2.0, 0.0]),
    )
    .unwrap();
    assert!(!strip.may_be_bounded() && rectangle(4.0, 2.0).may_be_bounded());
    let err = Bundle::from_parts(parts(strip)).unwrap_err();
    let found: Vec<(&str, &str)> = err
        .errors()
        .iter()
        .map(|e| (e.code.as_str(), e.pointer.as_str()))
        .collect();
    assert_eq!(found, [("unbounded_cell", "/segments/0/cell")]);
    // three walls whose normals span the plane but not positively: a wedge, unbounded; the
    // bundle's segment lies in it, yet the cell is refused
    let wedge = Halfspaces::new(
        DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0]),
        nalgebra::DVector::from_vec(vec![4.0, 2.0, 5.0]),
    )
    .unwrap();
    assert!(wedge.may_be_bounded() && !wedge.is_bounded());
    let err = Bundle::from_parts(parts(wedge)).unwrap_err();
    let codes: Vec<&str> = err.errors().iter().map(|e| e.code.as_str()).collect();
    assert_eq!(codes, ["unbounded_cell"], "{err:?}");
}

/// Unit normals from angles (2-D) or given rows, offsets 1: the origin is inside.
fn cell_of(rows: &[Vec<f64>]) -> Halfspaces {
    let d = rows[0].len();
    let f = DMatrix::from_fn(rows.len(), d, |i, j| rows[i][j]);
    Halfspaces::new(f, nalgebra::DVector::from_element(rows.len(), 1.0)).unwrap()
}

#[test]
fn boundedness_is_decided_exactly_in_one_two_and_three_dimensions() {
    // 1-D: an interval, and two walls on one side
    assert!(cell_of(&[vec![1.0], vec![-1.0]]).is_bounded());
    assert!(!cell_of(&[vec![1.0], vec![2.0]]).is_bounded());
    // 3-D: a cube, the cube without its top (an oblique wall that leans away does not close
    // it), and a tetrahedron
    let cube: Vec<Vec<f64>> = (0..3)
        .flat_map(|k| {
            [1.0, -1.0].map(|s| {
                let mut r = vec![0.0; 3];
                r[k] = s;
                r
            })
        })
        .collect();
    assert!(cell_of(&cube).is_bounded());
    let mut open = cube.clone();
    open.remove(4); // +z
    open.push(vec![1.0, 1.0, -0.5]);
    assert!(!cell_of(&open).is_bounded());
    let tetra = [
        vec![1.0, 1.0, 1.0],
        vec![-1.0, 0.0, 0.0],
        vec![0.0, -1.0, 0.0],
        vec![0.0, 0.0, -1.0],
    ];
    assert!(cell_of(&tetra).is_bounded());
    // 2-D, against the angles: bounded exactly when no gap between consecutive normal
    // directions reaches π
    let mut seed = 11u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut bounded, mut unbounded) = (0, 0);
    for _ in 0..2000 {
        let n = 3 + (next() * 5.0) as usize;
        let mut angles: Vec<f64> = (0..n).map(|_| next() * std::f64::consts::TAU).collect();
        angles.sort_by(f64::total_cmp);
        let gap = (angles.windows(2).map(|w| w[1] - w[0]))
            .chain([angles[0] + std::f64::consts::TAU - angles[n - 1]])
            .fold(0.0, f64::max);
        if (gap - std::f64::consts::PI).abs() < 1e-6 {
            continue; // too close to call for either test
        }
        let rows: Vec<Vec<f64>> = angles.iter().map(|a| vec![a.cos(), a.sin()]).collect();
        let want = gap < std::f64::consts::PI;
        assert_eq!(cell_of(&rows).is_bounded(), want, "{angles:?}");
        if want {
            bounded += 1
        } else {
            unbounded += 1
        }
    }
    assert!(bounded > 300 && unbounded > 300, "{bounded} {unbounded}");
}

#[test]
fn walls_are_normalized_or_kept_bit_for_bit_and_bad_walls_are_refused() {
    let h = Halfspaces::new(
        DMatrix::from_row_slice(1, 2, &[3.0, 4.0]),
        nalgebra::DVector::from_vec(vec![10.0]),
    )
    .unwrap();
    assert_eq!(h.normals().as_slice(), &[0.6, 0.8]);
    assert_eq!(h.offsets().as_slice(), &[2.0]);
    assert_eq!(h.clearance(&[0.0, 0.0]), 2.0);
    let (f, g) = h.clone().into_parts();
    assert_eq!(Halfspaces::from_unit_normals(f, g).unwrap(), h);
    let refused = |f: &[f64], g: &[f64]| {
        let f = DMatrix::from_row_slice(f.len() / 2, 2, f);
        let g = nalgebra::DVector::from_column_slice(g);
        (
            Halfspaces::new(f.clone(), g.clone()).err(),
            Halfspaces::from_unit_normals(f, g).err(),
        )
    };
    assert_eq!(
        refused(&[0.0, 0.0], &[1.0]).0,
        Some(HalfspacesError::ZeroNormal { wall: 0 })
    );
    assert_eq!(
        refused(&[3.0, 4.0], &[1.0]).1,
        Some(HalfspacesError::NotUnit { wall: 0 })
    );
    assert_eq!(
        refused(&[1.0, 0.0], &[1.0, 2.0]).0,
        Some(HalfspacesError::Mismatch {
            normals: 1,
            offsets: 2
        })
    );
    assert_eq!(
        refused(&[1.0, f64::NAN], &[1.0]).0,
        Some(HalfspacesError::NonFinite)
    );
}

/// The bundle's JSON document (feature `json`, on in the workspace's own build through the
/// documents crate): read and checked without the core, with pointers to what is wrong.
#[cfg(feature = "json")]
mod json {
    use super::{parts, rectangle};
    use crate::{Bundle, ControllerDoc, JsonError};

    /// What the service serves for the bundle of [`parts`], as a robot receives it.
    const SERVED: &str = r#"{
        "version": 1, "scenario_id": "by-hand", "dim": 2, "inputs": 2,
        "dynamics": {"a": [[0, 0], [0, 0]], "b": [[1, 0], [0, 1]]},
        "certificate": "cell", "clearance": 0, "disturbance_bound": 0, "switch_tolerance": 0,
        "segments": [{
            "duration": 4, "control_points": [[0, 1], [4, 1]], "velocity_points": [[1, 0]],
            "k_y": [[-2, 0], [0, -2]], "k_0": [[2, 0], [0, 2]], "k_1": [[1, 0], [0, 1]],
            "gamma": 2, "min_rate": 0,
            "cell": {"normals": [[1, 0], [-1, 0], [0, 1], [0, -1]], "offsets": [4, 0, 2, 0]}
        }]
    }"#;

    #[test]
    fn a_served_bundle_reads_back_into_the_runtime_and_writes_the_same() {
        let own = Bundle::from_parts(parts(rectangle(4.0, 2.0))).unwrap();
        let read = Bundle::from_json(SERVED).unwrap();
        assert_eq!(read, own);
        assert_eq!(Bundle::from_json(&own.to_json()).unwrap(), own);
        let doc = ControllerDoc::from(&own);
        assert_eq!(ControllerDoc::from_json(&doc.to_json()).unwrap(), doc);
        assert_eq!(doc.to_bundle().unwrap(), own);
    }

    /// `SERVED` with `from` replaced by `to`, read: the pointer of what is wrong.
    fn refused(from: &str, to: &str) -> JsonError {
        assert!(SERVED.contains(from), "{from}");
        Bundle::from_json(&SERVED.replacen(from, to, 1)).unwrap_err()
    }

    fn pointers(e: &JsonError) -> Vec<&str> {
        match e {
            JsonError::Json { pointer, .. } => vec![pointer.as_str()],
            JsonError::Invalid(inv) => inv.errors().iter().map(|e| e.pointer.as_str()).collect(),
        }
    }

    #[test]
    fn a_broken_bundle_is_refused_with_the_pointer_of_what_is_wrong() {
        // not of the document's shape: the pointer of the value
        for (from, to, at) in [
            (r#""gamma": 2"#, r#""gamma": "fast""#, "/segments/0/gamma"),
            (
                r#"[4, 0, 2, 0]"#,
                r#"[4, 0, 2, null]"#,
                "/segments/0/cell/offsets/3",
            ),
            (
                r#""certificate": "cell""#,
                r#""certificate": "ball""#,
                "/certificate",
            ),
            (
                r#""min_rate": 0"#,
                r#""min_rate": 0, "speed": 1"#,
                "/segments/0/speed",
            ),
            (r#""dim": 2,"#, "", ""),
        ] {
            let e = refused(from, to);
            assert!(matches!(e, JsonError::Json { .. }), "{from}: {e}");
            assert_eq!(pointers(&e), [at], "{from}: {e}");
        }
        let trailing = Bundle::from_json(&format!("{SERVED} {{}}")).unwrap_err();
        assert!(matches!(trailing, JsonError::Json { .. }), "{trailing}");
        // of the shape, but breaking a rule of the bundle: the pointer of every offending field
        for (from, to, at) in [
            (r#""version": 1"#, r#""version": 2"#, &["/version"][..]),
            (r#""gamma": 2"#, r#""gamma": 3"#, &["/segments/0/gamma"][..]),
            (
                r#""duration": 4"#,
                r#""duration": 0"#,
                &["/segments/0/duration"][..],
            ),
            (
                r#"[[1, 0]]"#,
                r#"[[2, 0]]"#,
                &["/segments/0/velocity_points"][..],
            ),
            (
                r#"[4, 0, 2, 0]"#,
                r#"[4, 0, 2]"#,
                &["/segments/0/cell/offsets"][..],
            ),
            (
                r#""k_1": [[1, 0], [0, 1]]"#,
                r#""k_1": [[1, 0]]"#,
                &["/segments/0/k_1"][..],
            ),
            (
                r#"[[1, 0], [-1, 0], [0, 1], [0, -1]], "offsets": [4, 0, 2, 0]"#,
                r#"[[0, 1], [0, -1]], "offsets": [2, 0]"#,
                &["/segments/0/cell"][..],
            ),
        ] {
            let e = refused(from, to);
            assert!(matches!(e, JsonError::Invalid(_)), "{from}: {e}");
            assert_eq!(pointers(&e), at, "{from}: {e}");
        }
    }
}
