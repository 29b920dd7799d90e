//! `linarm serve` over real HTTP and WebSocket against the embedded simulator in lockstep (paced
//! at a few times real time: the physics is the simulator's exact one whatever the load). Every
//! wait polls a condition with a bounded timeout; no assertion on wall-clock timing.

// Tests: a failed unwrap is a failed test (clippy.toml allows it inside #[test] fns only).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use serde_json::{json, Value};
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::Message;

struct Server {
    child: Child,
    addr: String,
    data: PathBuf,
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "linarm-serve-{tag}-{}-{}",
        std::process::id(),
        Instant::now().elapsed().as_nanos()
    ));
    let _ = std::fs::remove_dir_all(&d);
    d
}

impl Server {
    fn start(tag: &str, extra: &[&str]) -> Server {
        Self::start_in(temp_dir(tag), extra)
    }
    fn start_in(data: PathBuf, extra: &[&str]) -> Server {
        let mut child = Command::new(env!("CARGO_BIN_EXE_linarm"))
            .args([
                "serve",
                "--bind",
                "127.0.0.1:0",
                "--lockstep",
                "--speed",
                "5",
            ])
            .arg("--data")
            .arg(&data)
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap();
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let addr = line
            .trim()
            .strip_prefix("serving on http://")
            .and_then(|s| s.strip_suffix('/'))
            .unwrap_or_else(|| panic!("first line: {line:?}"))
            .to_owned();
        Server { child, addr, data }
    }
    fn url(&self, path: &str) -> String {
        format!("http://{}{path}", self.addr)
    }
    fn get(&self, path: &str) -> (u16, Value) {
        request(&self.url(path), "GET", None, &[])
    }
    fn post(&self, path: &str, body: &str) -> (u16, Value) {
        request(
            &self.url(path),
            "POST",
            Some(body),
            &[("Content-Type", "application/json")],
        )
    }
    fn ws(&self) -> Ws {
        ws_connect(&self.addr, &format!("http://{}", self.addr), "", None).unwrap()
    }
    fn session(&self, id: i64) -> Value {
        self.get(&format!("/api/sessions/{id}")).1
    }
    /// Poll until the session leaves `running` (bounded).
    fn wait_end(&self, id: i64, timeout_s: u64) -> Value {
        let end = Instant::now() + Duration::from_secs(timeout_s);
        loop {
            let s = self.session(id);
            if s["status"] != "running" {
                return s;
            }
            assert!(Instant::now() < end, "session {id} still running: {s}");
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    fn wait_status(&self, what: &str, timeout_s: u64, f: impl Fn(&Value) -> bool) -> Value {
        let end = Instant::now() + Duration::from_secs(timeout_s);
        loop {
            let s = self.get("/api/status").1;
            if f(&s) {
                return s;
            }
            assert!(Instant::now() < end, "{what}: {s}");
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn agent() -> ureq::Agent {
    ureq::Agent::config_builder()
        .http_status_as_error(false)
        .build()
        .into()
}

fn request(url: &str, method: &str, body: Option<&str>, headers: &[(&str, &str)]) -> (u16, Value) {
    let a = agent();
    let mut resp = match (method, body) {
        ("GET", _) => {
            let mut r = a.get(url);
            for (k, v) in headers {
                r = r.header(*k, *v);
            }
            r.call()
        }
        (_, b) => {
            let mut r = match method {
                "PUT" => a.put(url),
                "DELETE" => {
                    let mut r = a.delete(url).force_send_body();
                    for (k, v) in headers {
                        r = r.header(*k, *v);
                    }
                    let resp = r.send(b.unwrap_or("")).unwrap();
                    return finish(resp);
                }
                _ => a.post(url),
            };
            for (k, v) in headers {
                r = r.header(*k, *v);
            }
            r.send(b.unwrap_or(""))
        }
    }
    .unwrap();
    let status = resp.status().as_u16();
    let text = resp.body_mut().read_to_string().unwrap_or_default();
    (
        status,
        serde_json::from_str(&text).unwrap_or(Value::String(text)),
    )
}

fn finish(mut resp: ureq::http::Response<ureq::Body>) -> (u16, Value) {
    let status = resp.status().as_u16();
    let text = resp.body_mut().read_to_string().unwrap_or_default();
    (
        status,
        serde_json::from_str(&text).unwrap_or(Value::String(text)),
    )
}

type Ws = tungstenite::WebSocket<TcpStream>;

fn ws_connect(
    addr: &str,
    origin: &str,
    query: &str,
    cookie: Option<&str>,
) -> Result<Ws, tungstenite::Error> {
    let mut req = format!("ws://{addr}/ws{query}")
        .into_client_request()
        .unwrap();
    if !origin.is_empty() {
        req.headers_mut().insert("Origin", origin.parse().unwrap());
    }
    if let Some(c) = cookie {
        req.headers_mut().insert("Cookie", c.parse().unwrap());
    }
    let stream = TcpStream::connect(addr).unwrap();
    stream
        .set_read_timeout(Some(Duration::from_secs(2)))
        .unwrap();
    tungstenite::client(req, stream)
        .map(|(ws, _)| ws)
        .map_err(|e| match e {
            tungstenite::HandshakeError::Failure(e) => e,
            tungstenite::HandshakeError::Interrupted(_) => tungstenite::Error::ConnectionClosed,
        })
}

fn ws_status_of(e: &tungstenite::Error) -> u16 {
    match e {
        tungstenite::Error::Http(r) => r.status().as_u16(),
        other => panic!("expected an HTTP refusal, got {other:?}"),
    }
}

/// Read JSON messages until `f` says stop (bounded by `timeout_s`).
fn read_until(ws: &mut Ws, timeout_s: u64, mut f: impl FnMut(&Value) -> bool) {
    let end = Instant::now() + Duration::from_secs(timeout_s);
    while Instant::now() < end {
        match ws.read() {
            Ok(Message::Text(t)) => {
                let v: Value = serde_json::from_str(t.as_str()).unwrap();
                if f(&v) {
                    return;
                }
            }
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if e.kind() == std::io::ErrorKind::WouldBlock
                    || e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(e) => panic!("websocket: {e}"),
        }
    }
    panic!("websocket: condition not met within {timeout_s} s");
}

fn start(server: &Server, body: Value) -> i64 {
    let (code, v) = server.post("/api/sessions", &body.to_string());
    assert_eq!(code, 201, "{v}");
    v["id"].as_i64().unwrap()
}

#[test]
fn a_session_starts_streams_telemetry_and_stops() {
    let s = Server::start("stop", &[]);
    let mut ws = s.ws();
    let id = start(
        &s,
        json!({"patient": "P001", "reps": 50, "mode": "assistive"}),
    );
    let mut frames: Vec<Value> = Vec::new();
    let t0 = Instant::now();
    let mut first_wall = None;
    read_until(&mut ws, 60, |v| {
        if v["type"] == "telemetry" && v["session"] == id {
            first_wall.get_or_insert_with(Instant::now);
            frames.push(v.clone());
        }
        frames.len() >= 150
    });
    let wall = first_wall.map_or(0.0, |f| f.elapsed().as_secs_f64());
    let ts: Vec<f64> = frames.iter().map(|f| f["t"].as_f64().unwrap()).collect();
    let span = ts.last().unwrap() - ts.first().unwrap();
    let rate = (ts.len() - 1) as f64 / span;
    eprintln!(
        "telemetry: {} frames over {span:.2} s of session time ({rate:.1} per session second; {:.1} per wall second at 5x; first after {:.2} s)",
        ts.len(),
        (ts.len() - 1) as f64 / wall.max(1e-9),
        t0.elapsed().as_secs_f64() - wall
    );
    assert!(rate >= 30.0, "telemetry at {rate} Hz of session time");
    // Every field a trace needs, finite.
    for key in ["x", "x_ref", "force", "k", "rep", "reps"] {
        assert!(frames[100][key].is_number(), "{key}: {}", frames[100]);
    }
    let xs: Vec<f64> = frames.iter().map(|f| f["x"].as_f64().unwrap()).collect();
    let moved = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - xs.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(moved > 0.005, "the handle moved {moved} m");
    let st = s.get("/api/status").1;
    assert_eq!(st["session"]["id"], id);
    // Stop: the session ends `stopped`, the device is left disabled.
    let (code, v) = s.post("/api/stop", "{}");
    assert_eq!(code, 200, "{v}");
    let row = s.wait_end(id, 20);
    assert_eq!(row["status"], "stopped", "{row}");
    assert!(row["reps"].as_i64().unwrap() < 50);
    let st = s.wait_status("disabled after stop", 10, |v| {
        v["session"].is_null() && v["device"]["enabled"] == false
    });
    assert_eq!(st["device"]["estop"], false);
    // Stopping again: nothing is running.
    assert_eq!(s.post("/api/stop", "{}").0, 409);
}

#[test]
fn e_stop_latches_and_only_the_explicit_clear_clears_it() {
    let s = Server::start("estop", &[]);
    let mut ws = s.ws();
    let id = start(&s, json!({"patient": "P002", "reps": 50}));
    read_until(&mut ws, 60, |v| {
        v["type"] == "telemetry" && v["session"] == id
    });
    let (code, v) = s.post("/api/estop", "{}");
    assert_eq!(code, 200, "{v}");
    let row = s.wait_end(id, 20);
    assert_eq!(row["status"], "estop", "{row}");
    assert!(row["fault"].as_str().unwrap().contains("estop"), "{row}");
    let st = s.wait_status("e-stop latched", 10, |v| v["device"]["estop"] == true);
    assert!(
        st["device"]["faults"]
            .as_array()
            .unwrap()
            .iter()
            .any(|f| f["name"] == "ESTOP" && f["action"].as_str().is_some_and(|a| !a.is_empty())),
        "{st}"
    );
    // A new session, a stop, time: none of them clears it.
    let (code, v) = s.post("/api/sessions", &json!({"patient": "P002"}).to_string());
    assert_eq!(code, 409, "{v}");
    assert!(v["error"].as_str().unwrap().contains("e-stop"));
    assert_eq!(s.post("/api/stop", "{}").0, 409);
    std::thread::sleep(Duration::from_millis(600));
    assert_eq!(s.get("/api/status").1["device"]["estop"], true);
    assert_eq!(s.get("/api/sessions").1.as_array().unwrap().len(), 1);
    // The operator's explicit clear.
    let (code, v) = s.post("/api/estop/clear", "{}");
    assert_eq!(code, 200, "{v}");
    let st = s.get("/api/status").1;
    assert_eq!(st["device"]["estop"], false, "{st}");
    assert_eq!(
        st["device"]["enabled"], false,
        "the clear never enables: {st}"
    );
    // And a new session runs (a fresh enable).
    let id2 = start(&s, json!({"patient": "P002", "reps": 1, "lead_in": 0.2}));
    let row = s.wait_end(id2, 60);
    assert_eq!(row["status"], "completed", "{row}");
    assert_eq!(row["reps"], 1);
}

#[test]
fn invalid_requests_get_4xx_with_a_message_and_change_nothing() {
    let s = Server::start("invalid", &[]);
    let cases: Vec<(String, u16, &[&str])> = vec![
        (
            json!({"patient": "P", "k_d": 1e9}).to_string(),
            422,
            &["k_d", "1000"],
        ),
        (
            json!({"patient": "P", "reps": -1}).to_string(),
            422,
            &["reps", "[1, 1000]"],
        ),
        (
            json!({"patient": "P", "reps": 0}).to_string(),
            422,
            &["reps"],
        ),
        (
            json!({"patient": "P", "goal": 0.9}).to_string(),
            422,
            &["goal", "[0.15, 0.65]"],
        ),
        (
            json!({"patient": "P", "t_move": 0.01}).to_string(),
            422,
            &["t_move"],
        ),
        (
            json!({"patient": "P", "rest": -3}).to_string(),
            422,
            &["rest"],
        ),
        (r#"{"patient": "P", "k_d": NaN}"#.to_owned(), 400, &["JSON"]),
        (
            r#"{"patient": "P", "k_d": "nan"}"#.to_owned(),
            400,
            &["JSON"],
        ),
        (
            r#"{"patient": "P", "reps": 1.5}"#.to_owned(),
            400,
            &["JSON"],
        ),
        (
            json!({"patient": "P", "kind": "bilateral_mirror"}).to_string(),
            400,
            &["kind", "reaching"],
        ),
        (
            json!({"patient": "P", "mode": "turbo"}).to_string(),
            400,
            &["mode"],
        ),
        (
            json!({"patient": "P", "stiffness": 3}).to_string(),
            400,
            &["stiffness"],
        ),
        (
            json!({"patient": "Jane Doe"}).to_string(),
            422,
            &["patient"],
        ),
        (json!({"reps": 2}).to_string(), 400, &["patient"]),
        ("[1, 2".to_owned(), 400, &["JSON"]),
        (
            format!(r#"{{"patient": "P", "pad": "{}"}}"#, "x".repeat(100_000)),
            413,
            &["larger"],
        ),
    ];
    for (body, want, words) in &cases {
        let (code, v) = s.post("/api/sessions", body);
        let short: String = body.chars().take(60).collect();
        assert_eq!(code, *want, "{short}: {v}");
        let msg = v["error"]
            .as_str()
            .unwrap_or_else(|| panic!("{short}: {v}"));
        for w in *words {
            assert!(msg.contains(w), "{short}: {msg:?} lacks {w:?}");
        }
    }
    // Not JSON: refused before anything (CSRF-safe: forms cannot send application/json).
    let (code, v) = request(
        &s.url("/api/sessions"),
        "POST",
        Some("patient=P"),
        &[("Content-Type", "application/x-www-form-urlencoded")],
    );
    assert_eq!(code, 415, "{v}");
    let (code, _) = request(
        &s.url("/api/estop"),
        "POST",
        Some("{}"),
        &[("Content-Type", "text/plain")],
    );
    assert_eq!(code, 415);
    // A foreign Origin on a POST.
    let (code, v) = request(
        &s.url("/api/sessions"),
        "POST",
        Some(&json!({"patient": "P"}).to_string()),
        &[
            ("Content-Type", "application/json"),
            ("Origin", "http://evil.example"),
        ],
    );
    assert_eq!(code, 403, "{v}");
    // Nothing changed: no session recorded, none running, no e-stop.
    assert_eq!(s.get("/api/sessions").1, json!([]));
    let st = s.get("/api/status").1;
    assert!(st["session"].is_null(), "{st}");
    assert_eq!(st["device"]["estop"], false);
    // Programmes are validated the same way.
    let (code, v) = s.post(
        "/api/programmes",
        &json!({"patient": "P", "name": "x", "exercise": {"k_d": 1e9}}).to_string(),
    );
    assert_eq!(code, 422, "{v}");
    assert_eq!(s.get("/api/programmes").1, json!([]));
}

#[test]
fn a_non_loopback_bind_without_a_token_refuses_to_start() {
    let data = temp_dir("nobind");
    let out = Command::new(env!("CARGO_BIN_EXE_linarm"))
        .args(["serve", "--bind", "0.0.0.0:0", "--lockstep", "--data"])
        .arg(&data)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("token"), "{err}");
    assert!(out.stdout.is_empty());
    assert!(!data.exists(), "nothing is created when refusing");
}

#[test]
fn with_a_token_every_request_and_the_websocket_need_it() {
    let data = temp_dir("token");
    std::fs::create_dir_all(&data).unwrap();
    let tf = data.join("token.txt");
    let token = "0123456789abcdef0123456789abcdef";
    std::fs::write(&tf, format!("{token}\n")).unwrap();
    let s = Server::start_in(data.join("d"), &["--token-file", tf.to_str().unwrap()]);
    for path in [
        "/api/status",
        "/api/sessions",
        "/therapist",
        "/",
        "/assets/common.js",
    ] {
        let (code, v) = s.get(path);
        assert_eq!(code, 401, "{path}: {v}");
    }
    let (code, _) = s.post("/api/estop", "{}");
    assert_eq!(code, 401);
    assert!(!s.get("/api/status").1["device"]["estop"].is_boolean());
    let bad = request(
        &s.url("/api/status"),
        "GET",
        None,
        &[("Authorization", "Bearer wrong")],
    );
    assert_eq!(bad.0, 401);
    let auth = format!("Bearer {token}");
    let ok = request(
        &s.url("/api/status"),
        "GET",
        None,
        &[("Authorization", &auth)],
    );
    assert_eq!(ok.0, 200, "{}", ok.1);
    // The page's URL carries it once; the cookie carries it afterwards.
    let (code, _) = s.get(&format!("/therapist?token={token}"));
    assert_eq!(code, 200);
    let cookie = format!("linarm_token={token}");
    let ok = request(&s.url("/api/sessions"), "GET", None, &[("Cookie", &cookie)]);
    assert_eq!(ok.0, 200);
    // The WebSocket upgrade: 401 without, accepted with.
    let origin = format!("http://{}", s.addr);
    let e = ws_connect(&s.addr, &origin, "", None).unwrap_err();
    assert_eq!(ws_status_of(&e), 401);
    let mut ws = ws_connect(&s.addr, &origin, "", Some(&cookie)).unwrap();
    read_until(&mut ws, 10, |v| v["type"] == "hello");
    let mut ws = ws_connect(&s.addr, &origin, &format!("?token={token}"), None).unwrap();
    read_until(&mut ws, 10, |v| v["type"] == "hello");
}

#[test]
fn a_websocket_from_a_foreign_origin_is_refused() {
    let s = Server::start("origin", &[]);
    for origin in ["http://evil.example", "null", ""] {
        let e = ws_connect(&s.addr, origin, "", None).unwrap_err();
        assert_eq!(ws_status_of(&e), 403, "origin {origin:?}");
    }
    let mut ws = s.ws();
    read_until(&mut ws, 10, |v| {
        v["type"] == "hello" && v["client"].as_str().is_some_and(|c| !c.is_empty())
    });
}

#[test]
fn losing_the_page_that_started_a_session_stops_it_after_the_grace_period() {
    let s = Server::start("grace", &["--grace-ms", "500"]);
    let mut ws = s.ws();
    let mut client = String::new();
    read_until(&mut ws, 10, |v| {
        client = v["client"].as_str().unwrap_or_default().to_owned();
        v["type"] == "hello"
    });
    let id = start(&s, json!({"patient": "P003", "reps": 50, "client": client}));
    read_until(&mut ws, 60, |v| {
        v["type"] == "telemetry" && v["session"] == id
    });
    // Another page (the patient's) watching does not keep it alive.
    let mut other = s.ws();
    read_until(&mut other, 10, |v| v["type"] == "hello");
    drop(ws);
    let row = s.wait_end(id, 30);
    assert_eq!(row["status"], "stopped", "{row}");
}

#[test]
fn a_server_killed_mid_session_shows_the_session_interrupted_after_restart() {
    let data = temp_dir("kill9");
    let mut s = Server::start_in(data.clone(), &[]);
    let mut ws = s.ws();
    let id = start(&s, json!({"patient": "P004", "reps": 50}));
    read_until(&mut ws, 60, |v| {
        v["type"] == "telemetry" && v["session"] == id && v["t"].as_f64().unwrap_or(0.0) > 2.0
    });
    let log = PathBuf::from(s.session(id)["log_path"].as_str().unwrap());
    // kill -9: no chance to close anything.
    s.child.kill().unwrap();
    s.child.wait().unwrap();
    drop(s);
    let d = linarm_ctl::read_log(&log).unwrap();
    assert!(!d.complete);
    assert!(!d.records.is_empty());
    let s = Server::start_in(data, &[]);
    let row = s.session(id);
    assert_eq!(row["status"], "interrupted", "{row}");
    assert!(
        row["fault"].as_str().unwrap().contains("last flush"),
        "{row}"
    );
    assert!(row["duration_s"].as_f64().unwrap() > 1.0, "{row}");
    assert!(row["rom_m"].as_f64().is_some(), "{row}");
    // The log is served as it was, up to its last flush.
    let (code, csv) = s.get(&format!("/api/sessions/{id}/log.csv"));
    assert_eq!(code, 200);
    assert!(csv.as_str().unwrap().lines().count() > d.records.len() / 2);
    // Nothing is running; a new session can start.
    assert!(s.get("/api/status").1["session"].is_null());
}

#[test]
fn programmes_run_and_their_history_has_plots_csv_and_progress() {
    let s = Server::start("prog", &[]);
    let (code, p) = s.post(
        "/api/programmes",
        &json!({"patient": "P005", "name": "week 1", "exercise": {
            "kind": "hand_to_mouth", "mode": "resistive", "k_d": 150, "start": 0.3, "goal": 0.45,
            "t_move": 1.0, "reps": 1, "rest": 0.2, "lead_in": 0.2}})
        .to_string(),
    );
    assert_eq!(code, 201, "{p}");
    let pid = p["id"].as_i64().unwrap();
    assert_eq!(p["spec"]["kind"], "hand_to_mouth");
    let (code, p2) = request(
        &s.url(&format!("/api/programmes/{pid}")),
        "PUT",
        Some(
            &json!({"patient": "P005", "name": "week 1 (easier)", "exercise": {
            "mode": "assistive", "k_d": 120, "reps": 1, "t_move": 1.0, "lead_in": 0.2}})
            .to_string(),
        ),
        &[("Content-Type", "application/json")],
    );
    assert_eq!(code, 200, "{p2}");
    assert_eq!(p2["name"], "week 1 (easier)");
    let list = s.get("/api/programmes?patient=P005").1;
    assert_eq!(list.as_array().unwrap().len(), 1);
    let (code, v) = s.post(
        "/api/sessions",
        &json!({"programme": pid, "reps": 5}).to_string(),
    );
    assert_eq!(code, 400, "{v}");
    let id = start(&s, json!({"programme": pid}));
    let row = s.wait_end(id, 60);
    assert_eq!(row["status"], "completed", "{row}");
    assert_eq!(row["reps"], 1);
    assert_eq!(row["programme"], pid);
    assert!(row["rom_m"].as_f64().unwrap() > 0.05, "{row}");
    assert!(row["mean_force_n"].as_f64().unwrap() >= 0.0);
    let tr = s.get(&format!("/api/sessions/{id}/trace")).1;
    assert!(tr["complete"] == true, "{}", tr["complete"]);
    let n = tr["t"].as_array().unwrap().len();
    assert!(n > 100 && n <= 1500, "{n}");
    let csv = agent()
        .get(&s.url(&format!("/api/sessions/{id}/log.csv")))
        .call()
        .unwrap();
    assert!(csv
        .headers()
        .get("content-type")
        .unwrap()
        .to_str()
        .unwrap()
        .starts_with("text/csv"));
    let hist = s.get("/api/sessions?patient=P005").1;
    assert_eq!(hist.as_array().unwrap().len(), 1);
    assert_eq!(s.get("/api/sessions?patient=nobody").1, json!([]));
    let pats = s.get("/api/patients").1;
    assert_eq!(pats[0]["id"], "P005");
    // Archiving keeps it (nothing is deleted), and an archived programme does not start.
    let (code, _) = request(
        &s.url(&format!("/api/programmes/{pid}")),
        "DELETE",
        Some(""),
        &[("Content-Type", "application/json")],
    );
    assert_eq!(code, 200);
    assert_eq!(s.get("/api/programmes?patient=P005").1, json!([]));
    let all = s.get("/api/programmes?patient=P005&archived=true").1;
    assert_eq!(all[0]["archived"], true);
    let (code, _) = s.post("/api/sessions", &json!({"programme": pid}).to_string());
    assert_eq!(code, 409);
    assert_eq!(s.get("/api/programmes/999").0, 404);
    assert_eq!(s.get("/api/sessions/999").0, 404);
}

#[test]
fn the_data_folder_is_private_and_the_pages_are_served() {
    use std::os::unix::fs::PermissionsExt;
    let s = Server::start("files", &[]);
    let mode = std::fs::metadata(&s.data).unwrap().permissions().mode();
    assert_eq!(mode & 0o777, 0o700, "{mode:o}");
    assert!(Path::new(&s.data).join("linarm.sqlite3").exists());
    for (path, needle) in [("/", "game"), ("/therapist", "therapist.js")] {
        let (code, body) = s.get(path);
        assert_eq!(code, 200);
        assert!(body.as_str().unwrap().contains(needle), "{path}");
    }
    assert_eq!(s.get("/assets/nothing.js").0, 404);
}
