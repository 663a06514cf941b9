//! `splinetrack serve` as a process: JSON logs, a request, then SIGTERM ends it cleanly.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::Duration;

use splinetrack::http::probe::get_status;

#[cfg(unix)]
#[test]
fn sigterm_stops_the_server_cleanly() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_splinetrack"))
        .args([
            "serve",
            "--addr",
            "127.0.0.1:0",
            "--log-format",
            "json",
            "--workers",
            "1",
        ])
        .env("RUST_LOG", "info")
        .env("OPENBLAS_NUM_THREADS", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("the binary starts");
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let mut logs = Vec::new();
    let addr = loop {
        let line = lines
            .next()
            .expect("the server logs before it exits")
            .unwrap();
        let v: serde_json::Value = serde_json::from_str(&line).expect("a JSON log line");
        logs.push(v.clone());
        if v["fields"]["message"] == "listening" {
            break v["fields"]["addr"].as_str().unwrap().to_string();
        }
    };
    let addr = addr.parse().unwrap();
    assert_eq!(
        get_status(addr, "/readyz", Duration::from_secs(30)).unwrap(),
        200
    );
    // the shell's builtin kill: no dependency on a kill binary or a signals crate
    let killed = Command::new("sh")
        .args(["-c", &format!("kill -TERM {}", child.id())])
        .status()
        .unwrap();
    assert!(killed.success());
    for line in lines {
        logs.push(serde_json::from_str(&line.unwrap()).unwrap());
    }
    let status = child.wait().unwrap();
    assert!(status.success(), "exit status {status}");
    let messages: Vec<&str> = logs
        .iter()
        .filter_map(|v| v["fields"]["message"].as_str())
        .collect();
    for want in [
        "listening",
        "answered",
        "shutdown requested: not ready",
        "stopped",
    ] {
        assert!(
            messages.contains(&want),
            "{want:?} missing from {messages:?}"
        );
    }
    // the access log line carries the request id in its span
    let access = logs
        .iter()
        .find(|v| v["fields"]["message"] == "answered")
        .unwrap();
    assert!(access["span"]["request_id"].is_string(), "{access}");
}

/// With `--log-format json` a panic is one JSON log line, not the default hook's text on stderr
/// (which broke log collectors): the test runs itself again as a child process that sets up the
/// server's logging, as `serve` does, and panics on a thread.
#[test]
fn a_panic_is_logged_as_one_json_line() {
    const CHILD: &str = "SPLINETRACK_PANIC_CHILD";
    if std::env::var_os(CHILD).is_some() {
        splinetrack::http::init_tracing(splinetrack::config::LogFormat::Json);
        splinetrack::http::log_panics_through_tracing();
        let _ = std::thread::spawn(|| panic!("boom from a worker")).join();
        return;
    }
    let out = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "http_signal::a_panic_is_logged_as_one_json_line",
            "--nocapture",
            "--test-threads",
            "1",
        ])
        .env(CHILD, "1")
        .env("RUST_LOG", "info")
        .output()
        .expect("the test binary runs");
    assert!(out.status.success(), "{out:?}");
    // the harness writes its own words around the log (`test … ` before it, `ok` after)
    let stdout = String::from_utf8(out.stdout).unwrap();
    let logs: Vec<serde_json::Value> = stdout
        .lines()
        .filter_map(|l| l.find('{').map(|i| &l[i..]))
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{l}: {e}")))
        .collect();
    assert!(
        logs.iter()
            .any(|v| v["fields"]["panic"] == "boom from a worker" && v["level"] == "ERROR"),
        "{stdout}"
    );
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(
        !stderr.contains("panicked at"),
        "the default hook wrote: {stderr}"
    );
}
