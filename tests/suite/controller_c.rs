//! The C export (`splinetrack_documents::controller_header`): the generated header, compiled with
//! the system's C compiler, runs the runtime's tracker exactly. Recorded rollouts are fed to the
//! C tracker (through `tests/c/driver.c`) and to the Rust [`Tracker`] alike, and every return
//! code, segment, clock, monitoring value and command is compared; the header compiles
//! warning-free whichever of its functions a program uses; `examples/robot_loop.c` builds and
//! arrives.
//!
//! These tests need a C compiler (`cc`, or `$CC`): without one they fail, they do not skip.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};

use serde_json::{json, Value};
use splinetrack_core::runtime::unicycle::look_ahead;
use splinetrack_core::runtime::{Bundle, Governor, Status, Tracker};
use splinetrack_core::scenario::Scenario;
use splinetrack_core::synthesis::Controller;
use splinetrack_core::tolerance::TUBE_REL;
use splinetrack_documents::controller_header;

use crate::helpers::{example, scenario_of};
use crate::rollouts::{certified, run_with};

// ---------------------------------------------------------------------------------------------
// Compiling and running C
// ---------------------------------------------------------------------------------------------

/// The flags every C program here is compiled with.
const CFLAGS: &[&str] = &["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"];
/// Optimized, without floating-point contraction: C and Rust agree bit for bit.
const EXACT: &[&str] = &["-O2", "-ffp-contract=off"];

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

fn cc() -> String {
    std::env::var("CC")
        .ok()
        .filter(|c| !c.trim().is_empty())
        .unwrap_or_else(|| "cc".to_string())
}

/// A directory of its own under the system's temporary directory, removed when dropped.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> TempDir {
        static NEXT: AtomicUsize = AtomicUsize::new(0);
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!(
            "splinetrack-controller-c-{}-{tag}-{n}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
        TempDir(dir)
    }

    fn path(&self) -> &Path {
        &self.0
    }

    /// Writes `controller.h` of `bundle` into the directory.
    fn header(&self, bundle: &Bundle) -> PathBuf {
        let path = self.0.join("controller.h");
        std::fs::write(&path, controller_header(bundle)).unwrap();
        path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Compiles `source` with [`CFLAGS`] (and `extra`), `-I dir`, `-lm` into `dir/name`. Panics with
/// the compiler's output on a warning or error, and with a clear message without a compiler.
fn compile(dir: &Path, source: &Path, name: &str, extra: &[&str]) -> PathBuf {
    let exe = dir.join(name);
    let cc = cc();
    let out = Command::new(&cc)
        .args(CFLAGS)
        .args(extra)
        .arg("-I")
        .arg(dir)
        .arg(source)
        .arg("-o")
        .arg(&exe)
        .arg("-lm")
        .output()
        .unwrap_or_else(|e| {
            panic!(
                "the C export's tests need a C compiler, and `{cc}` could not be run ({e}): \
                 install one (Debian: apt-get install gcc) or point CC at it"
            )
        });
    assert!(
        out.status.success(),
        "`{cc} {} {}` failed:\n{}{}",
        CFLAGS.join(" "),
        extra.join(" "),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    exe
}

/// Runs `exe` with `input` on stdin; its exit status and stdout.
fn run_program(exe: &Path, input: &str) -> (std::process::ExitStatus, String) {
    use std::io::Write as _;
    let mut child = Command::new(exe)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{}: {e}", exe.display()));
    let mut stdin = child.stdin.take().expect("a piped stdin");
    let input = input.to_string();
    // written from a thread: the program's output could fill its pipe before it reads all input
    let writer = std::thread::spawn(move || stdin.write_all(input.as_bytes()));
    let out = child.wait_with_output().expect("the program runs");
    writer
        .join()
        .expect("the writer thread")
        .expect("the input is written");
    assert!(
        out.stderr.is_empty(),
        "{} wrote to stderr:\n{}",
        exe.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    (
        out.status,
        String::from_utf8_lossy(&out.stdout).into_owned(),
    )
}

// ---------------------------------------------------------------------------------------------
// The same calls in Rust and in C
// ---------------------------------------------------------------------------------------------

/// One call of the driver's (see `tests/c/driver.c`).
#[derive(Debug, Clone)]
enum Call {
    Init(Vec<f64>),
    Rate(f64),
    Governor(f64),
    Step {
        dt: f64,
        x: Vec<f64>,
    },
    Unicycle {
        dt: f64,
        pose: [f64; 3],
        lookahead: f64,
    },
}

impl Call {
    fn line(&self) -> String {
        let nums = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:?}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        match self {
            Call::Init(x) => format!("i {}", nums(x)),
            Call::Rate(s) => format!("r {s:?}"),
            Call::Governor(s) => format!("g {s:?}"),
            Call::Step { dt, x } => format!("s {dt:?} {}", nums(x)),
            Call::Unicycle {
                dt,
                pose,
                lookahead,
            } => format!("u {dt:?} {} {lookahead:?}", nums(pose)),
        }
    }
}

/// What a call returned, as the driver prints it: integers (codes, segment, flags) compare
/// exactly, numbers to a tolerance.
#[derive(Debug, Clone, PartialEq)]
struct Answer {
    op: char,
    ints: Vec<i64>,
    nums: Vec<f64>,
}

/// The integer and number fields of each answer's line, by its first letter.
fn parse_answer(line: &str) -> Answer {
    let mut tokens = line.split_whitespace();
    let op = tokens
        .next()
        .and_then(|t| t.chars().next())
        .unwrap_or_else(|| panic!("an empty answer line"));
    let rest: Vec<&str> = tokens.collect();
    let int = |t: &str| -> i64 { t.parse().unwrap_or_else(|e| panic!("{line:?}: {t}: {e}")) };
    let num = |t: &str| -> f64 { t.parse().unwrap_or_else(|e| panic!("{line:?}: {t}: {e}")) };
    let (ints, nums): (Vec<i64>, Vec<f64>) = match op {
        // i mode segment tau
        'i' => (vec![int(rest[0]), int(rest[1])], vec![num(rest[2])]),
        'r' => (vec![], vec![num(rest[0])]),
        'g' => (vec![int(rest[0])], vec![num(rest[1])]),
        // rc segment tau rate error clearance in_tube switched u… (vw…)
        's' | 'u' => {
            let ints = vec![int(rest[0]), int(rest[1]), int(rest[6]), int(rest[7])];
            let mut nums = vec![num(rest[2]), num(rest[3]), num(rest[4]), num(rest[5])];
            nums.extend(rest[8..].iter().map(|t| num(t)));
            (ints, nums)
        }
        _ => panic!("an unknown answer {line:?}"),
    };
    Answer { op, ints, nums }
}

/// The monitoring fields of the last accepted step (of the start, with rate 0, before any).
#[derive(Debug, Clone, Copy)]
struct Monitors {
    rate: f64,
    error: f64,
    clearance: f64,
    in_tube: i64,
    switched: i64,
}

impl Monitors {
    fn of(status: &Status) -> Monitors {
        Monitors {
            rate: status.rate,
            error: status.error,
            clearance: status.clearance,
            in_tube: status.in_tube.map_or(-1, i64::from),
            switched: i64::from(status.switched),
        }
    }
}

const NO_MONITORS: Monitors = Monitors {
    rate: 0.0,
    error: 0.0,
    clearance: 0.0,
    in_tube: -1,
    switched: 0,
};

/// What an accepted step of the Rust tracker did.
#[derive(Debug, Clone, Copy)]
struct Stepped {
    mode: i32,
    switched: bool,
    rate: f64,
    requested: f64,
}

impl Stepped {
    fn of(status: &Status, requested: f64) -> Stepped {
        Stepped {
            mode: status.mode.code(),
            switched: status.switched,
            rate: status.rate,
            requested,
        }
    }
}

/// The Rust runtime's answers to `calls`, in the driver's format, and what its accepted steps
/// did.
fn rust_answers(bundle: &Bundle, calls: &[Call]) -> (Vec<Answer>, Vec<Stepped>) {
    let d = bundle.dim();
    let m = bundle.inputs();
    let mut tracker: Option<Tracker> = None;
    let mut monitors = NO_MONITORS;
    let mut slow_from = 0.5;
    let mut u = vec![0.0; m];
    let mut vw = [0.0; 2];
    let mut answers = Vec::new();
    let mut modes = Vec::new();
    let tube = |error: f64| {
        bundle
            .tube_radius()
            .map_or(-1, |rho| i64::from(error <= rho * (1.0 + TUBE_REL)))
    };
    for call in calls {
        let answer = match call {
            Call::Init(x0) => {
                slow_from = 0.5;
                match Tracker::start(bundle, x0, None) {
                    Ok(t) => {
                        let cell = bundle.legs()[t.segment()].cell();
                        monitors = Monitors {
                            error: t.error(x0),
                            clearance: cell.clearance(x0),
                            in_tube: tube(t.error(x0)),
                            ..NO_MONITORS
                        };
                        let a = Answer {
                            op: 'i',
                            ints: vec![0, t.segment() as i64],
                            nums: vec![t.tau()],
                        };
                        tracker = Some(t);
                        a
                    }
                    Err(_) => {
                        monitors = NO_MONITORS;
                        tracker = None;
                        Answer {
                            op: 'i',
                            ints: vec![-5, 0],
                            nums: vec![0.0],
                        }
                    }
                }
            }
            Call::Rate(s) => {
                let t = tracker.as_mut().expect("a started tracker");
                Answer {
                    op: 'r',
                    ints: vec![],
                    nums: vec![t.set_rate(*s)],
                }
            }
            Call::Governor(f) => {
                let t = tracker.as_mut().expect("a started tracker");
                let g = Governor::new(*f);
                t.set_governor(g);
                if let Some(g) = g {
                    slow_from = g.slow_from();
                }
                Answer {
                    op: 'g',
                    ints: vec![i64::from(g.is_some())],
                    nums: vec![slow_from],
                }
            }
            Call::Step { dt, x } => {
                assert_eq!(x.len(), d);
                let (rc, segment, tau) = match tracker.as_mut() {
                    None => (-5, 0, 0.0),
                    Some(t) => {
                        let rc = match t.step(*dt, x, &mut u) {
                            Ok(status) => {
                                monitors = Monitors::of(&status);
                                modes.push(Stepped::of(&status, t.requested_rate()));
                                status.mode.code()
                            }
                            Err(e) => e.code(),
                        };
                        (rc, t.segment(), t.tau())
                    }
                };
                step_answer('s', rc, segment, tau, &monitors, &u, None)
            }
            Call::Unicycle {
                dt,
                pose,
                lookahead,
            } => {
                let t = tracker.as_mut().expect("a started tracker");
                // the command u of the look-ahead point, from a copy that steps alike
                let mut shadow = t.clone();
                let rc = match t.step_unicycle(*dt, pose, *lookahead, &mut vw) {
                    Ok(status) => {
                        monitors = Monitors::of(&status);
                        modes.push(Stepped::of(&status, t.requested_rate()));
                        status.mode.code()
                    }
                    Err(e) => e.code(),
                };
                let stepped =
                    lookahead.is_finite() && *lookahead > 0.0 && pose.iter().all(|v| v.is_finite());
                if stepped {
                    let q = look_ahead(pose, *lookahead);
                    let shadow_rc = match shadow.step(*dt, &q, &mut u) {
                        Ok(s) => s.mode.code(),
                        Err(e) => e.code(),
                    };
                    assert_eq!(shadow_rc, rc);
                    assert_eq!((shadow.segment(), shadow.tau()), (t.segment(), t.tau()));
                }
                step_answer('u', rc, t.segment(), t.tau(), &monitors, &u, Some(vw))
            }
        };
        answers.push(answer);
    }
    (answers, modes)
}

fn step_answer(
    op: char,
    rc: i32,
    segment: usize,
    tau: f64,
    monitors: &Monitors,
    u: &[f64],
    vw: Option<[f64; 2]>,
) -> Answer {
    let mut nums = vec![tau, monitors.rate, monitors.error, monitors.clearance];
    nums.extend_from_slice(u);
    nums.extend(vw.into_iter().flatten());
    Answer {
        op,
        ints: vec![
            i64::from(rc),
            segment as i64,
            monitors.in_tube,
            monitors.switched,
        ],
        nums,
    }
}

/// The largest differences found between C and Rust: of the commands (relative to
/// `max(1, |u|)`), and of every other number.
#[derive(Debug, Default, Clone, Copy)]
struct Differences {
    command: f64,
    other: f64,
}

/// Compiles the driver against `bundle`'s header, runs `calls` through it and through the Rust
/// tracker, and compares every answer: integers exactly, commands to 10⁻⁹ relative to
/// `max(1, |u|)`, the other numbers alike. Returns what the Rust tracker's accepted steps did and
/// the largest differences.
fn compare(
    bundle: &Bundle,
    calls: &[Call],
    tag: &str,
    flags: &[&str],
) -> (Vec<Stepped>, Differences) {
    let dir = TempDir::new(tag);
    dir.header(bundle);
    let exe = compile(dir.path(), &repo("tests/c/driver.c"), "driver", flags);
    let input: String = calls.iter().map(|c| c.line() + "\n").collect();
    let (status, stdout) = run_program(&exe, &input);
    assert!(status.success(), "{tag}: the driver exited with {status}");
    let got: Vec<Answer> = stdout.lines().map(parse_answer).collect();
    let (want, modes) = rust_answers(bundle, calls);
    assert_eq!(got.len(), want.len(), "{tag}: answers");
    let m = bundle.inputs();
    let mut diff = Differences::default();
    for (k, (g, w)) in got.iter().zip(&want).enumerate() {
        let at = || format!("{tag}: call {k} ({})", calls[k].line());
        assert_eq!((g.op, &g.ints), (w.op, &w.ints), "{}", at());
        assert_eq!(g.nums.len(), w.nums.len(), "{}", at());
        for (i, (a, b)) in g.nums.iter().zip(&w.nums).enumerate() {
            let rel = (a - b).abs() / b.abs().max(1.0);
            assert!(
                rel <= 1e-9 || a == b,
                "{}: number {i}: C {a:e}, Rust {b:e}",
                at()
            );
            // steps: tau, rate, error, clearance, then the commands u (and v, ω)
            let is_command = matches!(g.op, 's' | 'u') && i >= 4 && i < 4 + m + 2;
            if is_command {
                diff.command = diff.command.max(rel);
            } else {
                diff.other = diff.other.max(rel);
            }
        }
    }
    (modes, diff)
}

// ---------------------------------------------------------------------------------------------
// Bundles and recorded sequences
// ---------------------------------------------------------------------------------------------

struct Example {
    scenario: Scenario,
    controllers: Vec<Controller>,
}

impl Example {
    fn new(doc: &Value) -> Example {
        let scenario = scenario_of(doc);
        let controllers = certified(&scenario);
        Example {
            scenario,
            controllers,
        }
    }

    fn bundle(&self) -> Bundle {
        splinetrack_core::runtime::bundle_of_controllers(&self.scenario, &self.controllers)
            .expect("a bundle")
    }

    /// Each agent's path rows of a rollout sampled at every step.
    fn paths(&self, mut rollout: Value) -> Vec<Vec<Vec<f64>>> {
        rollout["sample_every"] = json!(1);
        let report = run_with(&self.scenario, &self.controllers, &rollout);
        report
            .agents
            .into_iter()
            .enumerate()
            .map(|(i, a)| {
                assert!(a.error.is_none(), "agent {i}: {:?}", a.error);
                a.path
            })
            .collect()
    }
}

/// When the requested rate changes, in seconds of the recording: the rate and from when.
type Schedule = [(f64, f64)];

/// The calls of one recorded integrator path: start at its first row, turn the governor on (with
/// `slow_from`, if any), then one step per row (the measured states at `dt`), with the rate
/// changes of `schedule`.
fn integrator_calls(
    path: &[Vec<f64>],
    dt: f64,
    slow_from: Option<f64>,
    schedule: &Schedule,
) -> Vec<Call> {
    let mut calls = vec![Call::Init(path[0][1..].to_vec())];
    calls.extend(slow_from.map(Call::Governor));
    let mut pending = schedule.iter().peekable();
    for row in path {
        while let Some(&&(t, s)) = pending.peek() {
            if row[0] + 1e-9 < t {
                break;
            }
            calls.push(Call::Rate(s));
            pending.next();
        }
        calls.push(Call::Step {
            dt,
            x: row[1..].to_vec(),
        });
    }
    calls
}

/// The calls of one recorded unicycle path (rows `[t, q_x, q_y, θ]`, `q` the look-ahead point
/// `lookahead` ahead of the axle), as [`integrator_calls`] but with steps of the axle's pose
/// `(q − ℓ(cosθ, sinθ), θ)`, through `splinetrack_look_ahead`, the step and
/// `splinetrack_wheels`.
fn unicycle_calls(
    path: &[Vec<f64>],
    lookahead: f64,
    slow_from: Option<f64>,
    schedule: &Schedule,
) -> Vec<Call> {
    integrator_calls(path, 0.01, slow_from, schedule)
        .into_iter()
        .map(|call| match call {
            Call::Init(x) => Call::Init(x[..2].to_vec()),
            Call::Step { dt, x } => {
                let theta = x[2];
                Call::Unicycle {
                    dt,
                    pose: [
                        x[0] - lookahead * theta.cos(),
                        x[1] - lookahead * theta.sin(),
                        theta,
                    ],
                    lookahead,
                }
            }
            other => other,
        })
        .collect()
}

/// The scenario document with every segment `k` times as long: a robot that follows it is
/// slower than the original plan, and falls behind a tracker of the original.
fn slowed(scenario: &Value, k: f64) -> Value {
    let mut doc = scenario.clone();
    for segment in doc["segments"].as_array_mut().expect("segments") {
        let t = segment["duration"].as_f64().expect("a duration");
        segment["duration"] = json!(k * t);
    }
    doc
}

/// The rate changes of the recordings: half speed, a pause, and on again.
const SCHEDULE: &Schedule = &[(1.0, 0.5), (2.0, 0.0), (2.5, 1.0)];

/// What the sequences made the tracker do, counted over the accepted steps.
#[derive(Debug, Default)]
struct Exercised {
    switches: usize,
    rests: usize,
    /// Tracking steps with the rate slowed (in effect strictly between 0 and 1).
    slowed: usize,
    /// Tracking steps paused (rate 0).
    paused: usize,
    /// Tracking steps the governor slowed: the rate in effect below the requested one.
    governed: usize,
}

impl Exercised {
    fn of(sequences: &[Vec<Stepped>]) -> Exercised {
        let mut e = Exercised::default();
        for steps in sequences {
            for s in steps {
                e.switches += usize::from(s.switched);
                e.rests += usize::from(s.mode == 1);
                if s.mode == 0 {
                    e.slowed += usize::from(s.rate > 0.0 && s.rate < 1.0);
                    e.paused += usize::from(s.rate == 0.0);
                    e.governed += usize::from(s.rate < s.requested);
                }
            }
        }
        e
    }
}

/// Every sequence ends at rest at the goal, for good.
fn assert_done(sequences: &[Vec<Stepped>], tag: &str) {
    for (i, steps) in sequences.iter().enumerate() {
        assert_eq!(
            steps.last().map(|s| s.mode),
            Some(2),
            "{tag}: sequence {i} does not end done"
        );
    }
}

/// Runs `sequences` through C and Rust (see [`compare`]) and prints the largest differences.
fn compare_all(bundle: &Bundle, sequences: &[Vec<Call>], tag: &str) -> Vec<Vec<Stepped>> {
    let all: Vec<Call> = sequences.iter().flatten().cloned().collect();
    let (_, diff) = compare(bundle, &all, tag, EXACT);
    assert!(
        diff.command == 0.0 && diff.other == 0.0,
        "{tag}: without contraction C and Rust agree bit for bit: {diff:?}"
    );
    eprintln!(
        "{tag}: {} calls; largest C - Rust difference: commands {:e} (relative to max(1, |u|)), \
         other numbers {:e}",
        all.len(),
        diff.command,
        diff.other
    );
    sequences
        .iter()
        .map(|calls| rust_answers(bundle, calls).1)
        .collect()
}

// ---------------------------------------------------------------------------------------------
// The tests
// ---------------------------------------------------------------------------------------------

/// Two cells (a cell certificate): the example's agents, two random ones, and a robot slower than
/// the plan, which reaches the end of segment 0's clock outside cell 1 and rests there until the
/// recording enters it; the governor on (it does nothing for cell certificates), the rate halved,
/// paused and restored.
#[test]
fn the_c_tracker_runs_two_cells_recordings_as_the_rust_tracker() {
    let doc = example("two-cells-rollout.json");
    let ex = Example::new(&doc["scenario"]);
    let bundle = ex.bundle();
    let mut rollout = doc["rollout"].clone();
    rollout["random_agents"] = json!({"count": 2, "seed": 1});
    let mut sequences: Vec<Vec<Call>> = ex
        .paths(rollout)
        .iter()
        .map(|p| integrator_calls(p, 0.01, Some(0.5), SCHEDULE))
        .collect();
    let slow = Example::new(&slowed(&doc["scenario"], 2.0));
    let slow_path = &slow.paths(json!({"agents": [{"start": [0.5, 0.6]}]}))[0];
    sequences.push(integrator_calls(slow_path, 0.01, Some(0.5), &[]));
    let steps = compare_all(&bundle, &sequences, "two cells");
    assert_done(&steps, "two cells");
    let slow_steps = steps.last().expect("the slow robot");
    assert!(
        slow_steps.iter().any(|s| s.mode == 1),
        "the slow robot never rested"
    );
    let e = Exercised::of(&steps);
    assert!(e.switches >= sequences.len() - 1, "{e:?}");
    assert!(e.slowed > 0 && e.paused > 0, "{e:?}");
}

/// The figure eight (ten cells): agents on and off the reference and a slower robot, which rests
/// at switching points.
#[test]
fn the_c_tracker_runs_figure_eight_recordings_as_the_rust_tracker() {
    let doc = example("figure-eight-rollout.json");
    let ex = Example::new(&doc["scenario"]);
    let bundle = ex.bundle();
    let schedule: &Schedule = &[(5.0, 0.5), (10.0, 0.0), (11.0, 1.0)];
    let rollout = json!({"agents": [{"start": [-4.0, -2.8]}, {"start": [-3.5, -1.5]}],
                         "random_agents": {"count": 2, "seed": 1}});
    let mut sequences: Vec<Vec<Call>> = ex
        .paths(rollout)
        .iter()
        .map(|p| integrator_calls(p, 0.01, Some(0.5), schedule))
        .collect();
    let slow = Example::new(&slowed(&doc["scenario"], 2.0));
    let slow_path = &slow.paths(json!({"agents": [{"start": [-4.0, -2.8]}]}))[0];
    sequences.push(integrator_calls(slow_path, 0.01, Some(0.5), &[]));
    let steps = compare_all(&bundle, &sequences, "figure eight");
    assert_done(&steps, "figure eight");
    for (i, st) in steps.iter().enumerate() {
        let switches = st.iter().filter(|s| s.switched).count();
        // the random starts lie in any cell: they switch fewer times
        assert!(switches >= 1, "sequence {i} never switched");
        if i == 0 || i == 4 {
            assert_eq!(switches, 9, "sequence {i}");
        }
    }
    let e = Exercised::of(&steps);
    assert!(e.rests > 0 && e.slowed > 0 && e.paused > 0, "{e:?}");
}

/// Built as firmware often is, in GNU C with the build machine's instruction set and contraction
/// on (`-std=gnu99 -O2 -march=native`: fused multiply-adds where the machine has them), the
/// figure eight's recordings still give the Rust tracker's answers to 10⁻⁹.
#[test]
fn the_c_tracker_agrees_to_1e_9_with_fused_multiply_adds() {
    let doc = example("figure-eight-rollout.json");
    let ex = Example::new(&doc["scenario"]);
    let bundle = ex.bundle();
    let rollout =
        json!({"agents": [{"start": [-4.0, -2.8]}], "random_agents": {"count": 1, "seed": 2}});
    let calls: Vec<Call> = ex
        .paths(rollout)
        .iter()
        .flat_map(|p| integrator_calls(p, 0.01, Some(0.5), SCHEDULE))
        .collect();
    let flags = ["-std=gnu99", "-O2", "-march=native", "-ffp-contract=fast"];
    let (_, diff) = compare(&bundle, &calls, "figure eight, contracted", &flags);
    eprintln!(
        "figure eight with contraction: {} calls, {diff:?}",
        calls.len()
    );
}

/// The tube example with unicycles (look-ahead 0.2 m) under the example's uniform noise, commands
/// `u` and the wheels' `(v, ω)` compared: the example's agents with the governor on; a unicycle
/// slower than the plan with the governor on, which makes the clock wait for it (the rate in
/// effect below the requested one), and the rate halved, paused and restored; and the same slow
/// unicycle without the governor, which reaches the end of segment 0's clock outside cell 1 and
/// rests.
///
/// (The recordings are open-loop for the tracker that replays them: a robot recorded at the
/// planned speed runs away from a paused reference, and past the tube's edge the governor would
/// hold the clock for good. A slow robot is what the governor is for.)
#[test]
fn the_c_tracker_runs_tube_unicycle_recordings_as_the_rust_tracker() {
    let doc = example("tube-two-cells-rollout.json");
    let ex = Example::new(&doc["scenario"]);
    let bundle = ex.bundle();
    let lookahead = 0.2;
    let model = json!({"kind": "unicycle", "lookahead": lookahead});
    let mut rollout = doc["rollout"].clone();
    rollout["model"] = model.clone();
    rollout["agents"] = json!([{"start": [0.5, 1.0], "heading": 0.0},
                               {"start": [0.5, 1.1], "heading": 1.0},
                               {"start": [0.4, 0.9], "heading": -0.5}]);
    rollout["random_agents"] = json!({"count": 2, "seed": 3, "region": "tube"});
    let mut sequences: Vec<Vec<Call>> = ex
        .paths(rollout)
        .iter()
        .map(|p| unicycle_calls(p, lookahead, Some(0.5), &[]))
        .collect();
    let slow = Example::new(&slowed(&doc["scenario"], 2.0));
    let slow_path = &slow.paths(json!({"agents": [{"start": [0.5, 1.0]}], "model": model}))[0];
    sequences.push(unicycle_calls(slow_path, lookahead, Some(0.5), SCHEDULE));
    sequences.push(unicycle_calls(slow_path, lookahead, None, &[]));
    let steps = compare_all(&bundle, &sequences, "tube, unicycle");
    assert_done(&steps, "tube, unicycle");
    for (i, st) in steps.iter().enumerate() {
        assert!(st.iter().any(|s| s.switched), "sequence {i} never switched");
    }
    let n = steps.len();
    let governed = Exercised::of(&steps[n - 2..n - 1]);
    assert!(
        governed.governed > 100 && governed.slowed > 0 && governed.paused > 0,
        "{governed:?}"
    );
    let rested = Exercised::of(&steps[n - 1..]);
    assert!(rested.rests > 0, "the slow robot never rested: {rested:?}");
}

/// A scenario in 3-D with a degree-1 segment (no second derivative in the closest-point search)
/// and a cubic, and dynamics that are not the single integrator: no unicycle helpers, padded
/// point arrays, every loop over `d = m = 3`.
fn three_d() -> Value {
    let box_walls = json!([
        [1, 0, 0],
        [-1, 0, 0],
        [0, 1, 0],
        [0, -1, 0],
        [0, 0, 1],
        [0, 0, -1]
    ]);
    json!({
        "cells": [{"halfspaces": {"normals": box_walls, "offsets": [4, 0, 2, 0, 2, 0]}},
                  {"halfspaces": {"normals": box_walls, "offsets": [7, -3, 2, 0, 2, 0]}}],
        "segments": [
            {"control_points": [[0.5, 1.0, 1.0], [3.5, 1.0, 1.2]], "duration": 4.0},
            {"control_points": [[3.5, 1.0, 1.2], [4.5, 1.5, 1.0], [5.5, 0.8, 1.1], [6.5, 1.0, 1.0]],
             "duration": 4.0}],
        "dynamics": {"a": [[0.0, 0.1, 0.0], [0.0, 0.0, 0.1], [0.0, 0.0, 0.0]],
                     "b": [[1.0, 0.2, 0.0], [0.0, 1.0, 0.0], [0.0, 0.1, 1.0]]}
    })
}

#[test]
fn the_c_tracker_runs_a_three_dimensional_recording_as_the_rust_tracker() {
    let ex = Example::new(&three_d());
    let bundle = ex.bundle();
    assert!(!bundle.dynamics().is_single_integrator());
    let sequences: Vec<Vec<Call>> = ex
        .paths(
            json!({"agents": [{"start": [0.5, 1.0, 1.0]}, {"start": [2.0, 0.3, 1.7]}],
                      "horizon": 12}),
        )
        .iter()
        .map(|p| integrator_calls(p, 0.01, Some(0.5), SCHEDULE))
        .collect();
    let steps = compare_all(&bundle, &sequences, "three dimensions");
    assert_done(&steps, "three dimensions");
    let e = Exercised::of(&steps);
    assert!(e.switches >= sequences.len(), "{e:?}");
}

/// The refusals and the edge cases of the C API, in C and in Rust alike: a start outside every
/// cell (−5 from every step until a new start), bad time steps (−3, before a bad state), states
/// with NaN or an infinity (−2), a zero time step, requested rates out of range or NaN,
/// governors on and off; for the unicycle, look-ahead distances that are not positive (−4) and
/// a pose with NaN (−2). A refused step leaves the command and the tracker unchanged.
#[test]
fn the_c_tracker_refuses_what_the_rust_tracker_refuses_with_the_same_codes() {
    let nan = f64::NAN;
    let inf = f64::INFINITY;
    let step = |dt: f64, x: &[f64]| Call::Step { dt, x: x.to_vec() };
    let ex = Example::new(&example("two-cells-rollout.json")["scenario"]);
    let calls = vec![
        Call::Init(vec![-1.0, -1.0]),
        step(0.01, &[0.5, 0.6]),
        Call::Init(vec![nan, 0.6]),
        step(0.01, &[0.5, 0.6]),
        Call::Init(vec![0.6, 0.7]),
        step(-0.01, &[0.5, 0.6]),
        step(inf, &[0.5, 0.6]),
        step(nan, &[nan, 0.6]),
        step(0.01, &[nan, 0.6]),
        step(0.01, &[0.5, -inf]),
        step(0.0, &[0.6, 0.7]),
        step(0.01, &[0.61, 0.7]),
        Call::Rate(nan),
        step(0.01, &[0.62, 0.7]),
        Call::Rate(2.0),
        step(0.01, &[0.63, 0.7]),
        Call::Rate(-1.0),
        Call::Rate(0.25),
        step(0.01, &[0.64, 0.7]),
        Call::Governor(1.0),
        Call::Governor(nan),
        Call::Governor(0.0),
        Call::Governor(-0.1),
        Call::Governor(0.99),
        step(0.01, &[0.65, 0.7]),
        step(1e3, &[0.65, 0.7]),
        step(0.01, &[3.5, 1.0]),
        step(0.01, &[3.5, 1.0]),
        step(1e3, &[5.5, 1.0]),
        step(0.01, &[5.5, 1.0]),
        step(0.01, &[nan, 1.0]),
        step(0.01, &[5.5, 1.0]),
    ];
    let (steps, _) = compare(&ex.bundle(), &calls, "refusals, two cells", EXACT);
    assert_eq!(
        steps.iter().map(|s| s.mode).collect::<Vec<_>>(),
        [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 2, 2],
        "{steps:?}"
    );

    let tube = Example::new(&example("tube-two-cells-rollout.json")["scenario"]);
    let uni = |dt: f64, pose: [f64; 3], lookahead: f64| Call::Unicycle {
        dt,
        pose,
        lookahead,
    };
    let calls = vec![
        Call::Init(vec![0.5, 1.0]),
        uni(0.01, [0.3, 1.0, 0.0], 0.2),
        uni(0.01, [0.3, 1.0, 0.0], 0.0),
        uni(0.01, [0.3, 1.0, 0.0], -0.2),
        uni(0.01, [0.3, 1.0, 0.0], nan),
        uni(0.01, [0.3, 1.0, 0.0], inf),
        uni(0.01, [0.3, nan, 0.0], 0.2),
        uni(0.01, [0.3, 1.0, inf], 0.2),
        uni(-1.0, [0.3, 1.0, 0.1], 0.2),
        uni(0.01, [0.31, 1.0, 0.1], 0.2),
        Call::Governor(0.5),
        uni(0.01, [0.3, 1.25, 0.1], 0.2),
    ];
    compare(&tube.bundle(), &calls, "refusals, unicycle", EXACT);
}

/// Stricter warnings that firmware builds use (GCC and Clang know them all).
const STRICT: &[&str] = &[
    "-O2",
    "-Wshadow",
    "-Wconversion",
    "-Wdouble-promotion",
    "-Wundef",
    "-Wstrict-prototypes",
    "-Wmissing-prototypes",
    "-Wcast-qual",
];

/// The header compiles warning-free (`-std=c99 -Wall -Wextra -Werror -pedantic`, optimized and
/// not, and with the [`STRICT`] warnings) in a program that calls only `splinetrack_init` and
/// `splinetrack_step`: no unused function or data warns. For cell and tube certificates, one
/// segment and many, the 2-D single integrator (with the unicycle helpers) and other dynamics in
/// 3-D.
#[test]
fn the_header_compiles_warning_free_when_a_program_uses_only_init_and_step() {
    let docs = [
        ("two cells", example("two-cells.json")),
        ("one cell", example("worked-example-1.json")),
        (
            "tube",
            example("tube-two-cells-rollout.json")["scenario"].clone(),
        ),
        ("three dimensions", three_d()),
    ];
    for (tag, doc) in docs {
        let bundle = Example::new(&doc).bundle();
        let dir = TempDir::new("init-and-step");
        dir.header(&bundle);
        for flags in [&["-O0"][..], &["-O2"], STRICT] {
            let exe = compile(
                dir.path(),
                &repo("tests/c/init_and_step.c"),
                "init_and_step",
                flags,
            );
            let (status, stdout) = run_program(&exe, "");
            assert!(status.success(), "{tag} {flags:?}: exit {status}: {stdout}");
        }
    }
}

/// `examples/robot_loop.c`, built against the header of `examples/two-cells.json`, runs its
/// simulated robot to the goal (with a pause on the way) and says so.
#[test]
fn the_robot_loop_example_builds_runs_and_arrives() {
    let bundle = Example::new(&example("two-cells.json")).bundle();
    let dir = TempDir::new("robot-loop");
    dir.header(&bundle);
    let exe = compile(
        dir.path(),
        &repo("examples/robot_loop.c"),
        "robot_loop",
        &["-O2"],
    );
    let (status, stdout) = run_program(&exe, "");
    assert!(
        status.success(),
        "robot_loop exited with {status}:\n{stdout}"
    );
    assert!(stdout.contains("arrived"), "{stdout}");
    assert!(stdout.contains("paused"), "{stdout}");
}
