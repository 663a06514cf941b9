//! The C export of a controller bundle: one self-contained C99 header that firmware includes to
//! run the certified controllers exactly as the runtime's [`Tracker`] does.
//!
//! The header holds the bundle as static const data (nothing the robot must recompute: the
//! velocity control points and the closest-point search's derivative points are precomputed
//! here, with the same arithmetic as the core) and the tracker as `static inline` functions that
//! repeat the core's operations in the core's order, so that a C compiler that neither contracts
//! nor reorders floating-point operations computes the same numbers bit for bit.
//!
//! [`Tracker`]: splinetrack_core::runtime::Tracker

use std::fmt::Write as _;

use splinetrack_core::runtime::{Bundle, Leg};
use splinetrack_core::scenario::Certificate;
use splinetrack_core::tolerance::{CLOSEST_TIME, TUBE_REL};

/// The C99 header of `bundle`: macros of its sizes and bounds, its segments as static const data,
/// the `splinetrack_tracker` type and the functions `splinetrack_init`, `splinetrack_step`,
/// `splinetrack_set_rate` and `splinetrack_set_governor` (and, for the 2-D single integrator,
/// `splinetrack_look_ahead` and `splinetrack_wheels`). It includes only `<math.h>` and
/// `<stddef.h>`, allocates nothing, and compiles warning-free with
/// `cc -std=c99 -Wall -Wextra -Werror -pedantic` whichever of its functions a program uses. The
/// header's opening comment says how to use it.
pub fn controller_header(bundle: &Bundle) -> String {
    let mut out = String::new();
    prologue(&mut out, bundle);
    data(&mut out, bundle);
    out.push_str(RUNTIME);
    if unicycle(bundle) {
        out.push_str(UNICYCLE);
    }
    out.push_str("\n#endif /* SPLINETRACK_CONTROLLER_H */\n");
    out
}

/// The unicycle helpers are emitted for the 2-D single integrator (`A = 0`, `B = I`) only: the
/// look-ahead point of a differential-drive robot is such a point.
fn unicycle(bundle: &Bundle) -> bool {
    bundle.dim() == 2 && bundle.inputs() == 2 && bundle.dynamics().is_single_integrator()
}

/// A C double literal of `v` that reads back as `v` exactly: Rust's shortest round-trip form
/// (`1.0`, `-0.0`, `1e-7`, `2.5e300`), which is valid C; negative values in parentheses, so that
/// a macro expands safely anywhere. (A bundle's numbers are finite; the others get `math.h`'s
/// macros all the same.)
fn num(v: f64) -> String {
    if v.is_nan() {
        "NAN".to_string()
    } else if v.is_infinite() {
        if v > 0.0 { "HUGE_VAL" } else { "(-HUGE_VAL)" }.to_string()
    } else if v.is_sign_negative() {
        format!("({v:?})")
    } else {
        format!("{v:?}")
    }
}

/// `v` as an initializer element (no parentheses needed there).
fn lit(v: f64) -> String {
    if v.is_finite() {
        format!("{v:?}")
    } else {
        num(v)
    }
}

/// Text for a comment: printable ASCII without `*`, `?` (no comment end, no trigraph) and
/// backslash; anything else becomes `_`.
fn comment_text(s: &str) -> String {
    s.chars()
        .map(|c| {
            if (c.is_ascii_graphic() || c == ' ') && !matches!(c, '*' | '?' | '\\') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// A C string literal of `s`'s bytes: octal escapes for everything but plain printable ASCII
/// (and for `?`, against trigraphs).
fn c_string(s: &str) -> String {
    let mut out = String::from("\"");
    for b in s.bytes() {
        if (0x20..=0x7e).contains(&b) && !matches!(b, b'"' | b'\\' | b'?') {
            out.push(char::from(b));
        } else {
            let _ = write!(out, "\\{b:03o}");
        }
    }
    out.push('"');
    out
}

fn max_points(bundle: &Bundle) -> usize {
    bundle
        .legs()
        .iter()
        .map(|l| l.segment().points().ncols())
        .max()
        .unwrap_or(2)
        .max(2)
}

fn max_walls(bundle: &Bundle) -> usize {
    bundle
        .legs()
        .iter()
        .map(|l| l.cell().walls())
        .max()
        .unwrap_or(1)
        .max(1)
}

/// The header's comment, include guard, includes and macros: each step writes its part.
fn prologue(out: &mut String, bundle: &Bundle) {
    header_comment(out, bundle);
    certificate_macros(out, bundle);
    bound_macros(out, bundle);
    dynamics_macros(out, bundle);
    mode_macros(out);
}

/// The comment saying what the header is and how to use it, the include guard and includes, the
/// sizes and the certificate's kinds.
fn header_comment(out: &mut String, bundle: &Bundle) {
    let (d, m, segments) = (bundle.dim(), bundle.inputs(), bundle.legs().len());
    let certificate = match bundle.certificate() {
        Certificate::Cell => {
            "cell certificates (every start in a cell's shrunk region)".to_string()
        }
        Certificate::Tube { radius } => {
            format!("a tube certificate of radius {radius:?} m around the reference")
        }
    };
    let _ = write!(
        out,
        r#"/*
 * controller.h: the certified tracking controller of the splinetrack scenario
 *     "{id}"
 * for firmware. Generated by splinetrack {version} from the scenario's controller bundle; do not
 * edit, generate it again from the bundle.
 *
 * {segments} segment(s) of a Bezier route in R^{d} with {m} input(s), under
 * {certificate}.
 * Per segment: the reference (control points and velocity control points), the gains K_y, K_0,
 * K_1 of u = K_y x + K_0 p + K_1 v, the certified rate gamma, the least clock rate the certificate
 * covers and the cell shrunk by the clearance (unit normals, offsets), as static const data.
 *
 * One self-contained C99 header: static const data and static inline functions, no heap, no
 * writable globals; it includes only <math.h> and <stddef.h> (link with -lm). Include it in the
 * translation unit that runs the controller (each one that includes it gets its own copy).
 *
 * Use, at the robot's own rate (dt need not be constant):
 *
 *     splinetrack_tracker tr;
 *     splinetrack_init(&tr, x0);          x0: the measured start (SPLINETRACK_D numbers)
 *     if (tr.mode < 0) ...                no cell contains x0: every step returns tr.mode
 *     for (;;) {{
 *         measure(x);                     the controlled point (SPLINETRACK_D numbers)
 *         rc = splinetrack_step(&tr, dt, x, u);
 *         if (rc < 0) ...                 refused: u and tr are unchanged
 *         else apply(u);                  SPLINETRACK_M numbers
 *         if (rc == SPLINETRACK_DONE) ... at rest at the goal, for good
 *     }}
 *
 * splinetrack_step applies the switching and rest rules to the measurement x (at the end of
 * segment e it switches to segment e + 1 at tau = 0 if x is in cell e + 1 shrunk by the
 * clearance, else rests at the switching point under cell e's controller until it is), computes
 * u = K_y x + K_0 p(tau) + K_1 s p'(tau) and then advances the reference clock,
 * tau = min(tau + s dt, T) (T once within SPLINETRACK_CLOCK_END_REL T of it). The rate s in effect is the requested
 * rate (splinetrack_set_rate, in [0, 1]; 1 after init), times the governor's factor for a tube
 * certificate (splinetrack_set_governor: 1 below max(slow_from * rho, beta / gamma), falling
 * linearly to 0 at the tube's edge, 0 beyond; off after init), raised to the segment's least
 * certified rate; 0 at rest.
 *
 * Return codes (of splinetrack_step; the unicycle helpers return 0 or a negative code):
 *     0  SPLINETRACK_TRACKING        following the active segment
 *     1  SPLINETRACK_AT_REST         at the switching point, waiting to enter the next cell
 *     2  SPLINETRACK_DONE            at rest at the goal, for good
 *    -2  SPLINETRACK_ERR_NON_FINITE  the measurement has a NaN or an infinity
 *    -3  SPLINETRACK_ERR_BAD_STEP    dt is negative or not finite
 *    -4  SPLINETRACK_ERR_LOOKAHEAD   a look-ahead distance that is not finite and positive
 *    -5  SPLINETRACK_ERR_START       the tracker's start was in no cell shrunk by the clearance
 *                                    (or not finite): splinetrack_init left it in this error
 *                                    state, and every step returns -5 until it is initialized
 *                                    again
 * (-1, the runtime's wrong-length error, cannot happen in C: the lengths are the macros.)
 * After each accepted step the tracker's monitoring fields say what it did: rate (in effect),
 * error (|x - p|, at rest the distance to the rest point), clearance (to the nearest wall of the
 * active cell shrunk by the clearance, negative outside it), in_tube (tube certificates: 1 or 0;
 * -1 for cell certificates) and switched (1 if this step switched segments).
 *
 * Numerics: the functions repeat the operations of splinetrack's Rust tracker in the same order.
 * Compile without -ffast-math (isfinite must work). Without floating-point contraction (GCC and
 * Clang: -ffp-contract=off; GCC's default with -std=c99) the commands equal the Rust tracker's
 * bit for bit; fused multiply-adds change the last bits only.
 */

#ifndef SPLINETRACK_CONTROLLER_H
#define SPLINETRACK_CONTROLLER_H

#include <math.h>
#include <stddef.h>

#define SPLINETRACK_SCENARIO_ID {id_string}

/* sizes */
#define SPLINETRACK_D {d}
#define SPLINETRACK_M {m}
#define SPLINETRACK_SEGMENTS {segments}
#define SPLINETRACK_MAX_POINTS {max_points}
#define SPLINETRACK_MAX_WALLS {max_walls}

/* the clock has reached a segment's end T once within this fraction of T of it */
#define SPLINETRACK_CLOCK_END_REL {clock_end_rel:e}

/* the certificate */
#define SPLINETRACK_CERTIFICATE_CELL 0
#define SPLINETRACK_CERTIFICATE_TUBE 1
"#,
        id = comment_text(bundle.scenario_id()),
        id_string = c_string(bundle.scenario_id()),
        version = env!("CARGO_PKG_VERSION"),
        max_points = max_points(bundle),
        max_walls = max_walls(bundle),
        clock_end_rel = splinetrack_core::tolerance::CLOCK_END_REL,
    );
}

/// The certificate in effect, and a tube's radius, edge and disturbance speed.
fn certificate_macros(out: &mut String, bundle: &Bundle) {
    match bundle.certificate() {
        Certificate::Cell => {
            out.push_str("#define SPLINETRACK_CERTIFICATE SPLINETRACK_CERTIFICATE_CELL\n");
        }
        Certificate::Tube { radius } => {
            let _ = write!(
                out,
                "#define SPLINETRACK_CERTIFICATE SPLINETRACK_CERTIFICATE_TUBE\n\
                 /* rho (m): the certificate keeps |x - p| within it */\n\
                 #define SPLINETRACK_TUBE_RADIUS {}\n\
                 /* in_tube is |x - p| <= rho (1 + 1e-9) */\n\
                 #define SPLINETRACK_TUBE_EDGE {}\n\
                 /* beta (m/s): the largest |B w| over the disturbances covered; in a segment of\n   \
                 rate gamma the disturbance alone can hold |e| at beta / gamma */\n\
                 #define SPLINETRACK_DISTURBANCE_SPEED {}\n",
                num(radius),
                num(radius * (1.0 + TUBE_REL)),
                num(bundle.disturbance_speed()),
            );
        }
    }
}

/// The switching tolerance, the clearance, the disturbance bound and the input bounds.
fn bound_macros(out: &mut String, bundle: &Bundle) {
    let _ = write!(
        out,
        "/* at the end of segment e the robot switches when its clearance in cell e + 1 is at\n   \
         least -SPLINETRACK_SWITCH_TOLERANCE (m) */\n\
         #define SPLINETRACK_SWITCH_TOLERANCE {}\n\
         /* the clearance r (m) the cells are shrunk by, and the disturbance bound (inf-norm\n   \
         of the input disturbance the certificate covers) */\n\
         #define SPLINETRACK_CLEARANCE {}\n\
         #define SPLINETRACK_DISTURBANCE_BOUND {}\n",
        num(bundle.switch_tolerance()),
        num(bundle.clearance()),
        num(bundle.disturbance_bound()),
    );
    if let Some(v) = bundle.max_input() {
        let _ = writeln!(
            out,
            "/* the certified inf-norm bound on u */\n#define SPLINETRACK_MAX_INPUT {}",
            num(v)
        );
    }
    if let Some(v) = bundle.max_speed() {
        let _ = writeln!(
            out,
            "/* the certified 2-norm bound on u */\n#define SPLINETRACK_MAX_SPEED {}",
            num(v)
        );
    }
}

/// The dynamics' matrices (for a plant model), and whether the unicycle helpers are defined.
fn dynamics_macros(out: &mut String, bundle: &Bundle) {
    let single = bundle.dynamics().is_single_integrator();
    let _ = write!(
        out,
        "\n/* the dynamics x' = A x + B u{}. SPLINETRACK_A and SPLINETRACK_B\n   \
         initialize double[SPLINETRACK_D][SPLINETRACK_D] and\n   \
         double[SPLINETRACK_D][SPLINETRACK_M], for a plant model, say (the controller does not\n   \
         need them) */\n\
         #define SPLINETRACK_SINGLE_INTEGRATOR {}\n\
         #define SPLINETRACK_A {}\n\
         #define SPLINETRACK_B {}\n",
        if single {
            " (the single integrator,\n   A = 0 and B = I)"
        } else {
            ""
        },
        u8::from(single),
        matrix_init(bundle.dynamics().a()),
        matrix_init(bundle.dynamics().b()),
    );
    if unicycle(bundle) {
        out.push_str(
            "/* the unicycle helpers splinetrack_look_ahead and splinetrack_wheels are defined */\n\
             #define SPLINETRACK_UNICYCLE 1\n",
        );
    }
}

/// The return codes, and the closest-point search's constants.
fn mode_macros(out: &mut String) {
    out.push_str(
        "\n/* modes (splinetrack_step's non-negative return codes) */\n\
         #define SPLINETRACK_TRACKING 0\n\
         #define SPLINETRACK_AT_REST 1\n\
         #define SPLINETRACK_DONE 2\n\
         /* errors */\n\
         #define SPLINETRACK_ERR_NON_FINITE (-2)\n\
         #define SPLINETRACK_ERR_BAD_STEP (-3)\n\
         #define SPLINETRACK_ERR_LOOKAHEAD (-4)\n\
         #define SPLINETRACK_ERR_START (-5)\n",
    );
    let _ = write!(
        out,
        "\n/* the closest-point search's constants (internal) */\n\
         #define SPLINETRACK_GOLDEN_RATIO_ {}\n\
         #define SPLINETRACK_CLOSEST_TIME_ {}\n",
        num((5f64.sqrt() - 1.0) / 2.0),
        num(CLOSEST_TIME),
    );
}

/// Rows of a matrix as `{a, b, …}` initializers, padded with rows of `width` zeros to `pad_rows`.
fn rows_init(out: &mut String, indent: &str, rows: &[Vec<f64>], pad_rows: usize, width: usize) {
    out.push_str("{\n");
    for i in 0..pad_rows.max(rows.len()) {
        let row: Vec<String> = match rows.get(i) {
            Some(r) => r.iter().map(|v| lit(*v)).collect(),
            None => vec!["0.0".to_string(); width],
        };
        let _ = writeln!(out, "{indent}    {{{}}},", row.join(", "));
    }
    let _ = write!(out, "{indent}}}");
}

/// The columns of `m` (`rows × cols`), as rows: control points `d × (n + 1)` become `n + 1`
/// points.
fn columns(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    m.column_iter()
        .map(|c| c.iter().copied().collect())
        .collect()
}

/// `{{a, b}, {c, d}}`: the rows of `m` as one initializer.
fn matrix_init(m: &nalgebra::DMatrix<f64>) -> String {
    let rows: Vec<String> = rows(m)
        .iter()
        .map(|r| {
            let r: Vec<String> = r.iter().map(|v| lit(*v)).collect();
            format!("{{{}}}", r.join(", "))
        })
        .collect();
    format!("{{{}}}", rows.join(", "))
}

fn rows(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

fn data(out: &mut String, bundle: &Bundle) {
    let (max_points, max_walls) = (max_points(bundle), max_walls(bundle));
    out.push_str(
        r#"
/* ------------------------------------------------------------------------------------------ */
/* data                                                                                         */
/* ------------------------------------------------------------------------------------------ */

/* One segment of the route and the controller of its cell. Point arrays hold one point per row,
   padded with zeros to SPLINETRACK_MAX_POINTS; wall arrays are padded to SPLINETRACK_MAX_WALLS. */
typedef struct {
    double duration;                                    /* T (s) */
    double inverse_duration;                            /* 1 / T */
    int points;                                         /* n + 1: control points of p */
    double p[SPLINETRACK_MAX_POINTS][SPLINETRACK_D];    /* P_0 .. P_n: p(tau), tau in [0, T] */
    double v[SPLINETRACK_MAX_POINTS][SPLINETRACK_D];    /* D^(1) = n/T (P_i+1 - P_i): p'(tau) */
    double dp_ds[SPLINETRACK_MAX_POINTS][SPLINETRACK_D];   /* T D^(1): dp/ds, s = tau/T */
    double d2p_ds2[SPLINETRACK_MAX_POINTS][SPLINETRACK_D]; /* T^2 D^(2) (n - 1 points; n >= 2) */
    double wp[SPLINETRACK_MAX_POINTS][SPLINETRACK_D];   /* C(n, i) P_i: p(tau) by splinetrack_bernstein_ */
    double wv[SPLINETRACK_MAX_POINTS][SPLINETRACK_D];   /* C(n - 1, i) D^(1)_i: p'(tau) likewise */
    double k_y[SPLINETRACK_M][SPLINETRACK_D];           /* u = K_y x + K_0 p + K_1 v */
    double k_0[SPLINETRACK_M][SPLINETRACK_D];
    double k_1[SPLINETRACK_M][SPLINETRACK_D];
    double gamma;                                       /* certified decay rate of |e| (1/s) */
    double min_rate;                                    /* least clock rate covered, in [0, 1] */
    int walls;                                          /* walls of the shrunk cell */
    double normals[SPLINETRACK_MAX_WALLS][SPLINETRACK_D]; /* unit normals f_i */
    double offsets[SPLINETRACK_MAX_WALLS];              /* g_i: f_i . x <= g_i inside */
} splinetrack_segment_data;
"#,
    );
    out.push_str(
        "\nstatic const splinetrack_segment_data splinetrack_segments[SPLINETRACK_SEGMENTS] = {\n",
    );
    for (e, leg) in bundle.legs().iter().enumerate() {
        leg_init(out, e, leg, max_points, max_walls);
    }
    out.push_str("};\n");
}

fn leg_init(out: &mut String, e: usize, leg: &Leg, max_points: usize, max_walls: usize) {
    let segment = leg.segment();
    let (d, points) = (segment.dim(), segment.points().ncols());
    let t = leg.duration();
    let velocity = leg
        .derivative_points(1)
        .cloned()
        .unwrap_or_else(|| segment.derivative_points(1));
    // the closest-point search's derivatives in s = τ/T, as `Bezier::closest_time` forms them
    let dp_ds = segment.derivative_points(1) * t;
    let d2p_ds2 = if segment.degree() >= 2 {
        columns(&(segment.derivative_points(2) * t.powi(2)))
    } else {
        Vec::new()
    };
    let law = leg.law();
    let cell = leg.cell();
    let offsets: Vec<String> = (0..max_walls)
        .map(|i| cell.offsets().get(i).map_or("0.0".to_string(), |v| lit(*v)))
        .collect();
    let _ = write!(
        out,
        "    {{ /* segment {e} */\n        \
         .duration = {},\n        \
         .inverse_duration = {},\n        \
         .points = {points},\n        \
         .p = ",
        lit(t),
        lit(leg.inverse_duration())
    );
    let ind = "        ";
    rows_init(out, ind, &columns(segment.points()), max_points, d);
    out.push_str(",\n        .v = ");
    rows_init(out, ind, &columns(&velocity), max_points, d);
    out.push_str(",\n        .dp_ds = ");
    rows_init(out, ind, &columns(&dp_ds), max_points, d);
    out.push_str(",\n        .d2p_ds2 = ");
    rows_init(out, ind, &d2p_ds2, max_points, d);
    let weighted = |q: usize| -> Vec<Vec<f64>> {
        leg.weighted_points(q)
            .map(|w| w.chunks(d).map(<[f64]>::to_vec).collect())
            .unwrap_or_default()
    };
    out.push_str(",\n        .wp = ");
    rows_init(out, ind, &weighted(0), max_points, d);
    out.push_str(",\n        .wv = ");
    rows_init(out, ind, &weighted(1), max_points, d);
    out.push_str(",\n        .k_y = ");
    rows_init(out, ind, &rows(&law.k_y()), law.inputs(), d);
    out.push_str(",\n        .k_0 = ");
    rows_init(out, ind, &rows(&law.k_0()), law.inputs(), d);
    out.push_str(",\n        .k_1 = ");
    rows_init(out, ind, &rows(&law.k_1()), law.inputs(), d);
    let _ = write!(
        out,
        ",\n        \
         .gamma = {},\n        \
         .min_rate = {},\n        \
         .walls = {},\n        \
         .normals = ",
        lit(leg.gamma()),
        lit(leg.min_rate()),
        cell.walls()
    );
    rows_init(out, ind, &rows(cell.normals()), max_walls, d);
    let _ = write!(
        out,
        ",\n        .offsets = {{{}}},\n    }},\n",
        offsets.join(", ")
    );
}

/// The tracker, generic over the macros and the data above.
const RUNTIME: &str = r#"
/* ------------------------------------------------------------------------------------------ */
/* the tracker                                                                                  */
/* ------------------------------------------------------------------------------------------ */

/* The tracker's state. Set by splinetrack_init; read the monitoring fields, change the rate and
   the governor with the functions below only. */
typedef struct {
    int segment;            /* the active segment (and cell), 0-based */
    double tau;             /* reference time on it (s), in [0, duration] */
    int mode;               /* SPLINETRACK_TRACKING, _AT_REST, _DONE; or SPLINETRACK_ERR_START */
    double requested_rate;  /* set by splinetrack_set_rate, in [0, 1] */
    int governor;           /* 1: the governor is on (it acts for tube certificates only) */
    double slow_from;       /* the governor slows from |e| = max(slow_from rho, beta / gamma) */
    /* monitoring: what the last accepted step did (init: of x0, with rate 0) */
    double rate;            /* the clock rate in effect (0 at rest) */
    double error;           /* |x - p|: at rest, the distance to the rest point */
    double clearance;       /* to the nearest wall of the active shrunk cell; < 0 outside */
    int in_tube;            /* tube certificates: |x - p| <= rho (1 + 1e-9); cells: -1 */
    int switched;           /* 1: the step switched to this segment (at tau = 0) */
} splinetrack_tracker;

/* sum_k a_k b_k, summed as the Rust core sums its dot products */
static inline double splinetrack_dot_(const double *a, const double *b, int n)
{
    double res = 0.0;
    double acc0 = 0.0, acc1 = 0.0, acc2 = 0.0, acc3 = 0.0;
    double acc4 = 0.0, acc5 = 0.0, acc6 = 0.0, acc7 = 0.0;
    int i = 0, k;
    while (n - i >= 8) {
        acc0 += a[i] * b[i];
        acc1 += a[i + 1] * b[i + 1];
        acc2 += a[i + 2] * b[i + 2];
        acc3 += a[i + 3] * b[i + 3];
        acc4 += a[i + 4] * b[i + 4];
        acc5 += a[i + 5] * b[i + 5];
        acc6 += a[i + 6] * b[i + 6];
        acc7 += a[i + 7] * b[i + 7];
        i += 8;
    }
    res += acc0 + acc4;
    res += acc1 + acc5;
    res += acc2 + acc6;
    res += acc3 + acc7;
    for (k = i; k < n; ++k) {
        res += a[k] * b[k];
    }
    return res;
}

/* |a|^2 */
static inline double splinetrack_norm2_(const double *a)
{
    double res = 0.0;
    res += splinetrack_dot_(a, a, SPLINETRACK_D);
    return res;
}

/* the Bezier curve of the n points pts at s in [0, 1], by de Casteljau */
static inline void splinetrack_casteljau_(const double pts[][SPLINETRACK_D], int n, double s,
                                          double out[SPLINETRACK_D])
{
    double w[SPLINETRACK_MAX_POINTS][SPLINETRACK_D];
    int i, k, level;
    for (i = 0; i < n; ++i) {
        for (k = 0; k < SPLINETRACK_D; ++k) {
            w[i][k] = pts[i][k];
        }
    }
    for (level = 1; level < n; ++level) {
        for (i = 0; i < n - level; ++i) {
            for (k = 0; k < SPLINETRACK_D; ++k) {
                double scaled = w[i][k] * (1.0 - s);
                w[i][k] = s * w[i + 1][k] + scaled;
            }
        }
    }
    for (k = 0; k < SPLINETRACK_D; ++k) {
        out[k] = w[0][k];
    }
}

/* sum_i w_i s^i (1 - s)^(n - i) for the n + 1 = points binomially weighted points w: acc <- w_0,
   then acc <- acc (1 - s) + w_i s^i point after point (the Rust runtime's arithmetic) */
static inline void splinetrack_bernstein_(const double w[][SPLINETRACK_D], int points, double s,
                                          double out[SPLINETRACK_D])
{
    double r = 1.0 - s, power = 1.0;
    int i, k;
    for (k = 0; k < SPLINETRACK_D; ++k) {
        out[k] = w[0][k];
    }
    for (i = 1; i < points; ++i) {
        power *= s;
        for (k = 0; k < SPLINETRACK_D; ++k) {
            out[k] = out[k] * r + w[i][k] * power;
        }
    }
}

/* min_i (g_i - f_i . x): positive inside the shrunk cell */
static inline double splinetrack_clearance_(const splinetrack_segment_data *seg, const double x[])
{
    double best = HUGE_VAL;
    int i, j;
    for (i = 0; i < seg->walls; ++i) {
        double dot = -0.0, h;
        for (j = 0; j < SPLINETRACK_D; ++j) {
            dot += seg->normals[i][j] * x[j];
        }
        h = seg->offsets[i] - dot;
        if (h < best) {
            best = h;
        }
    }
    return best;
}

/* |a - b| */
static inline double splinetrack_distance_(const double a[], const double b[])
{
    double acc = -0.0;
    int k;
    for (k = 0; k < SPLINETRACK_D; ++k) {
        double e = a[k] - b[k];
        acc += e * e;
    }
    return sqrt(acc);
}

/* |p(s) - x|^2, s = tau / T */
static inline double splinetrack_dist2_(const splinetrack_segment_data *seg, const double x[],
                                        double s)
{
    double q[SPLINETRACK_D];
    int k;
    splinetrack_casteljau_(seg->p, seg->points, s, q);
    for (k = 0; k < SPLINETRACK_D; ++k) {
        q[k] -= x[k];
    }
    return splinetrack_norm2_(q);
}

/* golden-section search for the least |p(s) - x| in [a, b] */
static inline double splinetrack_golden_(const splinetrack_segment_data *seg, const double x[],
                                         double a, double b)
{
    const double r = SPLINETRACK_GOLDEN_RATIO_;
    double c = b - r * (b - a);
    double d = a + r * (b - a);
    double fc = splinetrack_dist2_(seg, x, c);
    double fd = splinetrack_dist2_(seg, x, d);
    double mid, best;
    while (b - a > SPLINETRACK_CLOSEST_TIME_) {
        if (fc <= fd) {
            b = d;
            d = c;
            fd = fc;
            c = b - r * (b - a);
            fc = splinetrack_dist2_(seg, x, c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + r * (b - a);
            fd = splinetrack_dist2_(seg, x, d);
        }
    }
    mid = 0.5 * (a + b);
    /* the ends of the bracket can be the minimum (a curve's ends) */
    best = mid;
    if (splinetrack_dist2_(seg, x, a) < splinetrack_dist2_(seg, x, best)) {
        best = a;
    }
    if (splinetrack_dist2_(seg, x, mid) < splinetrack_dist2_(seg, x, best)) {
        best = mid;
    }
    if (splinetrack_dist2_(seg, x, b) < splinetrack_dist2_(seg, x, best)) {
        best = b;
    }
    return best;
}

/* Newton steps on (p(s) - x) . p'(s) = 0 from s, kept in [lo, hi] */
static inline double splinetrack_newton_(const splinetrack_segment_data *seg, const double x[],
                                         double s, double lo, double hi)
{
    int it, k;
    for (it = 0; it < 8; ++it) {
        double e[SPLINETRACK_D], v[SPLINETRACK_D], acc[SPLINETRACK_D];
        double g, h, next;
        splinetrack_casteljau_(seg->p, seg->points, s, e);
        for (k = 0; k < SPLINETRACK_D; ++k) {
            e[k] -= x[k];
        }
        splinetrack_casteljau_(seg->dp_ds, seg->points - 1, s, v);
        if (seg->points >= 3) {
            splinetrack_casteljau_(seg->d2p_ds2, seg->points - 2, s, acc);
        } else {
            for (k = 0; k < SPLINETRACK_D; ++k) {
                acc[k] = 0.0;
            }
        }
        g = splinetrack_dot_(e, v, SPLINETRACK_D);
        h = splinetrack_norm2_(v) + splinetrack_dot_(e, acc, SPLINETRACK_D);
        if (h <= 0.0 || g == 0.0) {
            break;
        }
        next = s - g / h;
        if (next < lo) {
            next = lo;
        }
        if (next > hi) {
            next = hi;
        }
        if (splinetrack_dist2_(seg, x, next) > splinetrack_dist2_(seg, x, s)) {
            break;
        }
        s = next;
    }
    return s;
}

/* the global minimizer of |p(tau) - x| over [0, T]: a dense scan of 32 n + 1 samples brackets
   every local minimum, golden-section search and then Newton steps refine each, the best wins
   (ties: the earliest) */
static inline double splinetrack_closest_time_(const splinetrack_segment_data *seg,
                                               const double x[])
{
    const int samples = 32 * (seg->points - 1) + 1;
    const double last = (double)(samples - 1);
    double best_v = HUGE_VAL, best_s = 0.0;
    double left = HUGE_VAL, here = splinetrack_dist2_(seg, x, 0.0 / last), right;
    int k;
    for (k = 0; k < samples; ++k) {
        right = k + 1 == samples ? HUGE_VAL
                                 : splinetrack_dist2_(seg, x, (double)(k + 1) / last);
        if (here <= left && here <= right) {
            double lo = (double)(k == 0 ? 0 : k - 1) / last;
            double hi = (double)(k + 1 < samples - 1 ? k + 1 : samples - 1) / last;
            double s = splinetrack_newton_(seg, x, splinetrack_golden_(seg, x, lo, hi), lo, hi);
            double v = splinetrack_dist2_(seg, x, s);
            if (v < best_v) {
                best_v = v;
                best_s = s;
            }
        }
        left = here;
        here = right;
    }
    return best_s * seg->duration;
}

/* p(tau) and p'(tau) of the active segment (the rest point and 0 at rest) */
static inline void splinetrack_reference_(const splinetrack_tracker *tr, double p[SPLINETRACK_D],
                                          double v[SPLINETRACK_D])
{
    const splinetrack_segment_data *seg = &splinetrack_segments[tr->segment];
    int k;
    if (tr->mode == SPLINETRACK_TRACKING) {
        double s = tr->tau * seg->inverse_duration;
        if (s < 0.0) {
            s = 0.0;
        }
        if (s > 1.0) {
            s = 1.0;
        }
        splinetrack_bernstein_(seg->wp, seg->points, s, p);
        splinetrack_bernstein_(seg->wv, seg->points - 1, s, v);
    } else {
        for (k = 0; k < SPLINETRACK_D; ++k) {
            p[k] = seg->p[seg->points - 1][k];
            v[k] = 0.0;
        }
    }
}

/* Starts the tracker of a robot at x0 (SPLINETRACK_D numbers): on the segment of the
   lowest-index cell whose shrunk region contains x0 (clearance >= 0), at the closest point
   tau0 = argmin |p(tau) - x0| of that segment, tracking, at the requested rate 1, without
   governor. If no cell contains x0 (or x0 is not finite), tr->mode is SPLINETRACK_ERR_START and
   every step returns it. */
static inline void splinetrack_init(splinetrack_tracker *tr, const double x0[])
{
    int e, k, found = -1;
    tr->segment = 0;
    tr->tau = 0.0;
    tr->mode = SPLINETRACK_ERR_START;
    tr->requested_rate = 1.0;
    tr->governor = 0;
    tr->slow_from = 0.5;
    tr->rate = 0.0;
    tr->error = 0.0;
    tr->clearance = 0.0;
    tr->in_tube = -1;
    tr->switched = 0;
    for (k = 0; k < SPLINETRACK_D; ++k) {
        if (!isfinite(x0[k])) {
            return;
        }
    }
    for (e = 0; e < SPLINETRACK_SEGMENTS; ++e) {
        if (splinetrack_clearance_(&splinetrack_segments[e], x0) >= 0.0) {
            found = e;
            break;
        }
    }
    if (found < 0) {
        return;
    }
    tr->segment = found;
    tr->tau = splinetrack_closest_time_(&splinetrack_segments[found], x0);
    tr->mode = SPLINETRACK_TRACKING;
    {
        double p[SPLINETRACK_D], v[SPLINETRACK_D];
        splinetrack_reference_(tr, p, v);
        tr->error = splinetrack_distance_(x0, p);
        tr->clearance = splinetrack_clearance_(&splinetrack_segments[found], x0);
#if SPLINETRACK_CERTIFICATE == SPLINETRACK_CERTIFICATE_TUBE
        tr->in_tube = tr->error <= SPLINETRACK_TUBE_EDGE;
#endif
    }
}

/* Sets the requested clock rate s, clamped into [0, 1] (NaN pauses): 0 pauses the reference, 1
   runs it as planned. The rate in effect is raised to the segment's least certified rate. */
static inline void splinetrack_set_rate(splinetrack_tracker *tr, double s)
{
    if (isnan(s)) {
        s = 0.0;
    }
    if (s < 0.0) {
        s = 0.0;
    }
    if (s > 1.0) {
        s = 1.0;
    }
    tr->requested_rate = s;
}

/* Turns the governor on with slow_from in [0, 1) (the clock slows from
   |e| = max(slow_from * rho, SPLINETRACK_DISTURBANCE_SPEED / gamma) and
   stops at |e| = rho); anything else turns it off. It acts for tube certificates only. */
static inline void splinetrack_set_governor(splinetrack_tracker *tr, double slow_from)
{
    if (slow_from >= 0.0 && slow_from < 1.0) {
        tr->governor = 1;
        tr->slow_from = slow_from;
    } else {
        tr->governor = 0;
    }
}

/* the switching and rest rules for the measurement x; whether it switched */
static inline int splinetrack_resolve_(splinetrack_tracker *tr, const double x[])
{
    int at_end = tr->mode == SPLINETRACK_TRACKING
                 && tr->tau >= splinetrack_segments[tr->segment].duration;
    int last;
    if (!(at_end || tr->mode == SPLINETRACK_AT_REST)) {
        return 0;
    }
    last = tr->segment + 1 >= SPLINETRACK_SEGMENTS;
    if (!last
        && splinetrack_clearance_(&splinetrack_segments[tr->segment + 1], x)
               >= -SPLINETRACK_SWITCH_TOLERANCE) {
        tr->segment += 1;
        tr->tau = 0.0;
        tr->mode = SPLINETRACK_TRACKING;
        return 1;
    }
    if (at_end) {
        tr->mode = last ? SPLINETRACK_DONE : SPLINETRACK_AT_REST;
    }
    return 0;
}

/* One control step: the command u (SPLINETRACK_M numbers) for the measured position x
   (SPLINETRACK_D numbers) at the current reference time, after which the clock advances by
   rate * dt (dt: seconds since the last step, >= 0). Returns the mode the command was computed
   in (SPLINETRACK_TRACKING, _AT_REST, _DONE), or a negative code, leaving u and tr unchanged:
   SPLINETRACK_ERR_BAD_STEP (dt), SPLINETRACK_ERR_NON_FINITE (x), SPLINETRACK_ERR_START. */
static inline int splinetrack_step(splinetrack_tracker *tr, double dt, const double x[],
                                   double u[])
{
    const splinetrack_segment_data *seg;
    double p[SPLINETRACK_D], v[SPLINETRACK_D];
    double error, rate;
    int switched, j, k;
    if (tr->mode < 0) {
        return tr->mode;
    }
    if (!(isfinite(dt) && dt >= 0.0)) {
        return SPLINETRACK_ERR_BAD_STEP;
    }
    for (k = 0; k < SPLINETRACK_D; ++k) {
        if (!isfinite(x[k])) {
            return SPLINETRACK_ERR_NON_FINITE;
        }
    }
    /* measure: the switching and rest rules, the reference in use, the rate in effect */
    switched = splinetrack_resolve_(tr, x);
    seg = &splinetrack_segments[tr->segment];
    splinetrack_reference_(tr, p, v);
    error = splinetrack_distance_(x, p);
    if (tr->mode == SPLINETRACK_TRACKING) {
        double governed = tr->requested_rate;
#if SPLINETRACK_CERTIFICATE == SPLINETRACK_CERTIFICATE_TUBE
        if (tr->governor) {
            const double rho = SPLINETRACK_TUBE_RADIUS;
            const double settled = SPLINETRACK_DISTURBANCE_SPEED / seg->gamma;
            const double slowed = tr->slow_from * rho;
            const double from = slowed > settled ? slowed : settled;
            double factor;
            if (error >= rho) {
                factor = 0.0;
            } else if (error <= from) {
                factor = 1.0;
            } else {
                factor = (rho - error) / (rho - from);
            }
            governed = tr->requested_rate * factor;
        }
#endif
        rate = governed < seg->min_rate ? seg->min_rate : governed;
    } else {
        rate = 0.0;
    }
    for (k = 0; k < SPLINETRACK_D; ++k) {
        v[k] *= rate;
    }
    tr->rate = rate;
    tr->error = error;
    tr->clearance = splinetrack_clearance_(seg, x);
#if SPLINETRACK_CERTIFICATE == SPLINETRACK_CERTIFICATE_TUBE
    tr->in_tube = error <= SPLINETRACK_TUBE_EDGE;
#else
    tr->in_tube = -1;
#endif
    tr->switched = switched;
    /* command: u = K_y x + K_0 p + K_1 v, summed in this order */
    for (j = 0; j < SPLINETRACK_M; ++j) {
        double acc = 0.0;
        for (k = 0; k < SPLINETRACK_D; ++k) {
            acc += seg->k_y[j][k] * x[k];
        }
        for (k = 0; k < SPLINETRACK_D; ++k) {
            acc += seg->k_0[j][k] * p[k];
        }
        for (k = 0; k < SPLINETRACK_D; ++k) {
            acc += seg->k_1[j][k] * v[k];
        }
        u[j] = acc;
    }
    /* advance: never past the segment's end (the next measurement decides what follows) */
    if (tr->mode == SPLINETRACK_TRACKING) {
        /* near T the clock has reached it (a sum of steps falls short by rounding) */
        double next = tr->tau + rate * dt;
        tr->tau = next >= seg->duration * (1.0 - SPLINETRACK_CLOCK_END_REL) ? seg->duration : next;
    }
    return tr->mode;
}
"#;

/// The differential-drive helpers (2-D single integrators only).
const UNICYCLE: &str = r#"
/* ------------------------------------------------------------------------------------------ */
/* a differential-drive robot steered through its look-ahead point                              */
/* ------------------------------------------------------------------------------------------ */

/* The look-ahead point q = (x + l cos(theta), y + l sin(theta)) of the axle pose
   (x, y, theta), l = lookahead (m) > 0: the point to measure for splinetrack_step. Returns 0, or
   SPLINETRACK_ERR_LOOKAHEAD, SPLINETRACK_ERR_NON_FINITE (pose), leaving q unchanged. */
static inline int splinetrack_look_ahead(const double pose[3], double lookahead, double q[2])
{
    double s, c;
    if (!(isfinite(lookahead) && lookahead > 0.0)) {
        return SPLINETRACK_ERR_LOOKAHEAD;
    }
    if (!(isfinite(pose[0]) && isfinite(pose[1]) && isfinite(pose[2]))) {
        return SPLINETRACK_ERR_NON_FINITE;
    }
    s = sin(pose[2]);
    c = cos(pose[2]);
    q[0] = pose[0] + lookahead * c;
    q[1] = pose[1] + lookahead * s;
    return 0;
}

/* The forward speed and turn rate vw = (v, omega) = M(theta) u that move the look-ahead point
   with the velocity u of splinetrack_step, M(theta) = [[cos, sin], [-sin / l, cos / l]]
   (unsaturated). Returns 0, or SPLINETRACK_ERR_LOOKAHEAD, leaving vw unchanged. */
static inline int splinetrack_wheels(double theta, const double u[2], double lookahead,
                                     double vw[2])
{
    double s, c;
    if (!(isfinite(lookahead) && lookahead > 0.0)) {
        return SPLINETRACK_ERR_LOOKAHEAD;
    }
    s = sin(theta);
    c = cos(theta);
    vw[0] = c * u[0] + s * u[1];
    vw[1] = (c * u[1] - s * u[0]) / lookahead;
    return 0;
}
"#;
