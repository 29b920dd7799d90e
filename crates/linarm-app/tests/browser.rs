//! The pages in a real browser: Debian's headless Chromium driven over WebDriver (plain HTTP to
//! `chromedriver`), against `linarm serve` on its lockstep simulator paced at real time.
//!
//! The therapist's page programmes and starts a 2-rep session, its live trace moves, STOP stops
//! it (checked in `/api/status`); the patient's page draws the game, follows the handle, and the
//! space bar stops a session. Screenshots go to `target/browser/` (and to `docs/` with
//! `LINARM_UPDATE_SCREENSHOTS=1`).
//!
//! Needs `chromium` and `chromium-driver` (`scripts/browser-setup.sh`, run by `scripts/test.sh`,
//! which sets `LINARM_BROWSER_TEST=1`: then a missing driver is a failure, not a skip).

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use serde_json::{json, Value};
use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

struct Kill(Child);
impl Drop for Kill {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn agent() -> ureq::Agent {
    ureq::Agent::config_builder()
        .http_status_as_error(false)
        .timeout_global(Some(Duration::from_secs(60)))
        .build()
        .into()
}

fn call(method: &str, url: &str, body: Option<Value>) -> Value {
    let a = agent();
    let mut r = match (method, body) {
        ("GET", _) => a.get(url).call(),
        ("DELETE", _) => a.delete(url).call(),
        (_, b) => a
            .post(url)
            .header("Content-Type", "application/json")
            .send(b.unwrap_or(json!({})).to_string()),
    }
    .unwrap_or_else(|e| panic!("{method} {url}: {e}"));
    let text = r.body_mut().read_to_string().unwrap_or_default();
    serde_json::from_str(&text).unwrap_or(Value::String(text))
}

fn which(cmd: &str) -> Option<PathBuf> {
    std::env::var_os("PATH").and_then(|p| {
        std::env::split_paths(&p)
            .map(|d| d.join(cmd))
            .find(|f| f.is_file())
    })
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn poll<T>(what: &str, timeout_s: u64, mut f: impl FnMut() -> Option<T>) -> T {
    let end = Instant::now() + Duration::from_secs(timeout_s);
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(Instant::now() < end, "timed out: {what}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

struct Browser {
    base: String,
    _driver: Kill,
}

const ELEM: &str = "element-6066-11e4-a52e-4f735466cecf";

impl Browser {
    fn start() -> Browser {
        let port = free_port();
        let driver = Command::new("chromedriver")
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let driver = Kill(driver);
        let root = format!("http://127.0.0.1:{port}");
        poll("chromedriver ready", 30, || {
            agent()
                .get(&format!("{root}/status"))
                .call()
                .ok()
                .filter(|r| r.status().is_success())
        });
        let binary = ["/usr/bin/chromium", "/usr/lib/chromium/chromium"]
            .into_iter()
            .find(|p| std::path::Path::new(p).exists())
            .unwrap_or("/usr/bin/chromium");
        let caps = json!({"capabilities": {"alwaysMatch": {
            "browserName": "chrome",
            "goog:chromeOptions": {
                "binary": binary,
                "args": ["--headless=new", "--no-sandbox", "--disable-gpu",
                         "--disable-dev-shm-usage", "--window-size=1366,900",
                         "--force-device-scale-factor=1"]
            }
        }}});
        let v = call("POST", &format!("{root}/session"), Some(caps));
        let id = v["value"]["sessionId"]
            .as_str()
            .unwrap_or_else(|| panic!("no WebDriver session: {v}"))
            .to_owned();
        Browser {
            base: format!("{root}/session/{id}"),
            _driver: driver,
        }
    }
    fn cmd(&self, method: &str, path: &str, body: Option<Value>) -> Value {
        let v = call(method, &format!("{}{path}", self.base), body);
        if let Some(err) = v["value"].get("error") {
            panic!("WebDriver {path}: {err}: {}", v["value"]["message"]);
        }
        v["value"].clone()
    }
    fn go(&self, url: &str) {
        self.cmd("POST", "/url", Some(json!({ "url": url })));
    }
    fn el(&self, css: &str) -> String {
        let v = self.cmd(
            "POST",
            "/element",
            Some(json!({"using": "css selector", "value": css})),
        );
        v[ELEM]
            .as_str()
            .unwrap_or_else(|| panic!("element {css}: {v}"))
            .to_owned()
    }
    fn click(&self, css: &str) {
        let e = self.el(css);
        self.cmd("POST", &format!("/element/{e}/click"), Some(json!({})));
    }
    fn fill(&self, css: &str, text: &str) {
        let e = self.el(css);
        self.cmd("POST", &format!("/element/{e}/clear"), Some(json!({})));
        self.cmd(
            "POST",
            &format!("/element/{e}/value"),
            Some(json!({ "text": text })),
        );
    }
    fn js(&self, script: &str) -> Value {
        self.cmd(
            "POST",
            "/execute/sync",
            Some(json!({"script": script, "args": []})),
        )
    }
    fn key(&self, key: &str) {
        self.cmd(
            "POST",
            "/actions",
            Some(json!({"actions": [{"type": "key", "id": "kb", "actions": [
                {"type": "keyDown", "value": key}, {"type": "keyUp", "value": key}]}]})),
        );
    }
    fn screenshot(&self, name: &str) -> PathBuf {
        let b64 = self.cmd("GET", "/screenshot", None);
        let png = base64_decode(b64.as_str().unwrap());
        assert!(png.starts_with(b"\x89PNG"), "not a PNG");
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/browser");
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::write(&path, &png).unwrap();
        if std::env::var_os("LINARM_UPDATE_SCREENSHOTS").is_some() {
            let docs = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/img");
            std::fs::create_dir_all(&docs).unwrap();
            std::fs::write(docs.join(name), &png).unwrap();
        }
        path
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = agent().delete(&self.base).call();
    }
}

fn base64_decode(s: &str) -> Vec<u8> {
    let val = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => u32::from(c - b'A'),
            b'a'..=b'z' => u32::from(c - b'a') + 26,
            b'0'..=b'9' => u32::from(c - b'0') + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        })
    };
    let mut out = Vec::new();
    let (mut acc, mut bits) = (0u32, 0);
    for c in s.bytes().filter_map(val) {
        acc = (acc << 6) | c;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
        }
    }
    out
}

fn server(data: &std::path::Path) -> (Kill, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_linarm"))
        .args([
            "serve",
            "--bind",
            "127.0.0.1:0",
            "--lockstep",
            "--speed",
            "1",
        ])
        .arg("--data")
        .arg(data)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let url = line.trim().strip_prefix("serving on ").unwrap().to_owned();
    (Kill(child), url.trim_end_matches('/').to_owned())
}

#[test]
fn therapist_and_patient_pages_in_headless_chromium() {
    if which("chromedriver").is_none() {
        assert!(
            std::env::var_os("LINARM_BROWSER_TEST").is_none(),
            "LINARM_BROWSER_TEST is set but chromedriver is not on PATH (scripts/browser-setup.sh)"
        );
        eprintln!("skipped: no chromedriver on PATH (bash scripts/browser-setup.sh installs it)");
        return;
    }
    let data = std::env::temp_dir().join(format!("linarm-browser-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&data);
    let (_srv, url) = server(&data);
    let b = Browser::start();
    let t_all = Instant::now();

    // ---- therapist: programme and start a 2-rep session ----
    b.go(&format!("{url}/therapist"));
    poll("the page connects", 20, || {
        let t = b.js("return document.getElementById('conn').textContent");
        (t == "connected").then_some(())
    });
    b.fill("#patient", "P100");
    b.js("document.getElementById('patient').dispatchEvent(new Event('change'))");
    b.fill("#reps", "2");
    b.fill("#k_d", "250");
    b.fill("#pname", "two reps");
    b.click("#save");
    poll("programme saved", 10, || {
        let m = b.js("return document.getElementById('msg').textContent");
        m.as_str().filter(|m| m.contains("saved")).map(|_| ())
    });
    b.click("#startbtn");
    let id = poll("session started", 10, || {
        let s = call("GET", &format!("{url}/api/status"), None);
        s["session"]["id"].as_i64()
    });
    // The live trace moves: frames arrive and the handle's trace spans millimetres.
    let moved = poll("the live trace moves", 60, || {
        let v = b.js("if (live.x.length < 60) return null; \
             return Math.max(...live.x) - Math.min(...live.x);");
        v.as_f64().filter(|m| *m > 0.01)
    });
    // Telemetry frames received by the page over 2 s of its own clock.
    b.js("window.__f0 = liveConn.frames; window.__t0 = performance.now();");
    let rate = poll("2 s of telemetry at the page", 20, || {
        b.js("const dt = performance.now() - window.__t0; \
              return dt >= 2000 ? (liveConn.frames - window.__f0) * 1000 / dt : null;")
            .as_f64()
    });
    eprintln!("live trace: the handle moved {moved:.3} m; {rate} telemetry frames/s at the page");
    assert!(rate >= 30.0, "{rate} frames/s at the page");
    let shot = b.screenshot("therapist.png");
    eprintln!("screenshot: {}", shot.display());
    b.click("#stopbtn");
    poll("stopped", 30, || {
        let s = call("GET", &format!("{url}/api/status"), None);
        s["session"].is_null().then_some(())
    });
    let row = call("GET", &format!("{url}/api/sessions/{id}"), None);
    assert_eq!(row["status"], "stopped", "{row}");
    let st = call("GET", &format!("{url}/api/status"), None);
    assert_eq!(st["device"]["enabled"], false, "{st}");
    assert_eq!(row["spec"]["reps"], 2);
    assert_eq!(row["spec"]["k_d"], 250.0);
    // The history shows it, with a plot and a CSV link.
    poll("history row", 10, || {
        let n = b.js("return document.querySelectorAll('#hist-body tr td a').length");
        (n.as_i64().unwrap_or(0) >= 1).then_some(())
    });

    // The page's header follows (its WebSocket status).
    poll("the page shows no session", 10, || {
        let t = b.js("return document.getElementById('sess').textContent");
        t.as_str()
            .filter(|t| t.starts_with("no session"))
            .map(|_| ())
    });
    // A past session's plot and the progress view.
    b.js("document.querySelector('#hist-body button').click(); document.getElementById('history').scrollIntoView();");
    poll("the past session is plotted", 10, || {
        let t = b.js("return document.getElementById('past-title').textContent");
        t.as_str().filter(|t| t.contains("records")).map(|_| ())
    });
    b.screenshot("therapist-history.png");

    // ---- patient: the game follows the handle; the space bar stops ----
    b.go(&format!("{url}/"));
    poll("the game connects", 20, || {
        b.js("return st.connected")
            .as_bool()
            .filter(|c| *c)
            .map(|_| ())
    });
    let r = call(
        "POST",
        &format!("{url}/api/sessions"),
        Some(json!({"patient": "P100", "reps": 6, "lead_in": 0.2})),
    );
    let id2 = r["id"].as_i64().unwrap_or_else(|| panic!("{r}"));
    let x0 = poll("the game sees the handle", 60, || {
        b.js("return st.running && st.xe !== null ? st.x : null")
            .as_f64()
    });
    let x1 = poll("the handle moves on screen", 30, || {
        b.js("return st.x")
            .as_f64()
            .filter(|x| (x - x0).abs() > 0.01)
    });
    poll("a target lights up", 30, || {
        (b.js("return st.stars").as_i64().unwrap_or(0) >= 1).then_some(())
    });
    eprintln!("game: handle {x0:.3} → {x1:.3} m, a target reached");
    // The canvas is drawn (not blank): sample the handle's blue somewhere on it.
    let blue = b.js(
        "const c = document.getElementById('game'); const g = c.getContext('2d'); \
         const d = g.getImageData(0, 0, c.width, c.height).data; let n = 0; \
         for (let i = 0; i < d.length; i += 16) if (d[i] < 90 && d[i+1] > 140 && d[i+2] > 220) n++; return n;",
    );
    assert!(blue.as_i64().unwrap_or(0) > 50, "handle not drawn: {blue}");
    b.screenshot("patient.png");
    b.key(" ");
    poll("space bar stopped it", 30, || {
        let s = call("GET", &format!("{url}/api/status"), None);
        s["session"].is_null().then_some(())
    });
    let row = call("GET", &format!("{url}/api/sessions/{id2}"), None);
    assert_eq!(row["status"], "stopped", "{row}");
    eprintln!("browser test: {:.1} s", t_all.elapsed().as_secs_f64());
    let _ = std::fs::remove_dir_all(&data);
}
