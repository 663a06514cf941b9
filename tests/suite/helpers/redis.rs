//! A real `redis-server` for the tests of replicas: one per test (it starts in milliseconds), on a
//! free port of 127.0.0.1 with no persistence, killed when dropped (a failing test's too). Absent, the tests that need it skip with a message, except
//! where it is required (`SPLINETRACK_REQUIRE_REDIS=1`, which `.ci/run` sets, or `CI`): there a
//! missing server fails them.

use std::net::TcpListener;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

pub struct RedisServer {
    pub port: u16,
    child: Option<Child>,
}

fn program() -> Option<String> {
    let p = std::env::var("REDIS_SERVER").unwrap_or_else(|_| "redis-server".into());
    Command::new(&p)
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .ok()
        .filter(|s| s.success())
        .map(|_| p)
}

fn required() -> bool {
    std::env::var_os("SPLINETRACK_REQUIRE_REDIS").is_some_and(|v| v == "1")
        || std::env::var_os("CI").is_some()
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

impl RedisServer {
    /// A new server, or `None` (after saying why) when `redis-server` is not installed and not
    /// required.
    pub fn start(test: &str) -> Option<RedisServer> {
        let Some(program) = program() else {
            assert!(
                !required(),
                "{test}: redis-server is required here (SPLINETRACK_REQUIRE_REDIS or CI is set) \
                 but is not installed: apt-get install redis-server"
            );
            eprintln!(
                "SKIP {test}: redis-server is not installed (apt-get install redis-server); \
                 the tests of replicas sharing a store did not run"
            );
            return None;
        };
        let mut server = RedisServer {
            port: free_port(),
            child: None,
        };
        server.launch(&program);
        Some(server)
    }

    fn launch(&mut self, program: &str) {
        let child = Command::new(program)
            .args(["--port", &self.port.to_string()])
            .args(["--bind", "127.0.0.1", "--save", "", "--appendonly", "no"])
            .args(["--databases", "16", "--protected-mode", "yes"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("redis-server starts");
        self.child = Some(child);
        let until = Instant::now() + Duration::from_secs(10);
        while std::net::TcpStream::connect(("127.0.0.1", self.port)).is_err() {
            assert!(
                Instant::now() < until,
                "redis-server did not listen within 10 s"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// The URL of database `db` (0–15) of this server.
    pub fn url(&self, db: u8) -> String {
        format!("redis://127.0.0.1:{}/{db}", self.port)
    }

    /// Kills the server (SIGKILL: as a crash would); its data is gone.
    pub fn kill(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }

    /// Starts it again on the same port, empty.
    pub fn restart(&mut self) {
        self.kill();
        let program = program().expect("redis-server is still installed");
        self.launch(&program);
    }

    /// A client of database `db`, for what the tests do behind the service's back.
    pub async fn client(&self, db: u8) -> redis::aio::MultiplexedConnection {
        redis::Client::open(self.url(db))
            .expect("a redis URL")
            .get_multiplexed_async_connection()
            .await
            .expect("the test's own connection to redis")
    }
}

impl Drop for RedisServer {
    fn drop(&mut self) {
        self.kill();
    }
}
