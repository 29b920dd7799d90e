//! `linarm serve`: the therapy app in the browser (`docs/app.md`).
//!
//! * `device.rs` — the device thread: the one owner of the device; sessions through
//!   [`linarm_ctl::run_exercise`] on it, telemetry out through a channel that never blocks it.
//! * `api.rs` — the JSON API and its validation; `ws.rs` — the WebSocket; `auth.rs` — token and
//!   CSRF checks; `db.rs` — SQLite (patients, programmes, sessions; versioned migrations);
//!   `state.rs` — what they share; `assets.rs` — the pages, embedded in the binary.
//!
//! Start-up: the data folder (created 0700), the database (migrated), sessions left `running` by a
//! server that died are closed as `interrupted` from their crash-safe logs, the device, then the
//! listener; the first line of standard output is `serving on http://ADDR/`. SIGINT/SIGTERM stop
//! a running session safely before the server exits.

mod api;
mod assets;
mod auth;
pub mod db;
mod device;
mod state;
mod ws;

use crate::common::{parse_baud, parse_watchdog_ms};
use axum::extract::DefaultBodyLimit;
use axum::routing::{get, post};
use axum::Router;
use linarm_ctl::{LinarmError, PatientSpec};
use state::{DeviceView, Shared};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::Duration;

/// The simulated patient of the embedded simulator.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum SimPatient {
    /// Hand off the handle.
    Free,
    /// A hand following the exercise's movement.
    Reaching,
}

/// `linarm serve` arguments.
#[derive(clap::Args, Clone, Debug)]
pub struct ServeArgs {
    /// Address to listen on. Anything but loopback needs --token-file or --generate-token.
    #[arg(long, default_value = "127.0.0.1:8080")]
    bind: SocketAddr,
    /// Data folder (database and session logs; created 0700).
    #[arg(long, default_value = "linarm-data")]
    data: PathBuf,
    /// Read the access token from this file (at least 16 characters).
    #[arg(long)]
    token_file: Option<PathBuf>,
    /// Generate an access token and print it once (second line of standard output).
    #[arg(long)]
    generate_token: bool,
    /// Serial port of the device (e.g. /dev/serial/by-id/...). Default: an embedded simulator.
    #[arg(long)]
    port: Option<PathBuf>,
    /// Baud rate.
    #[arg(long, default_value = "1000000", value_parser = parse_baud)]
    baud: u32,
    /// Embedded simulator on simulated time, paced at --speed × real time (deterministic
    /// physics: the tests).
    #[arg(long)]
    lockstep: bool,
    /// Lockstep pace: simulated seconds per wall second, 0.1 to 100.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Host state watchdog in ms, 3 to 1000.
    #[arg(long, default_value = "50", value_parser = parse_watchdog_ms)]
    watchdog_ms: f64,
    /// How long a session outlives the loss of the WebSocket of the page that started it, in ms
    /// (200 to 30 000).
    #[arg(long, default_value_t = 3000)]
    grace_ms: u64,
    /// Embedded simulator: the simulated patient.
    #[arg(long, value_enum, default_value_t = SimPatient::Reaching)]
    sim_patient: SimPatient,
}

/// Why `serve` did not start (exit 2: the arguments; 1: the machine).
enum ServeError {
    Usage(String),
    Other(String),
}

impl From<LinarmError> for ServeError {
    fn from(e: LinarmError) -> Self {
        ServeError::Other(e.to_string())
    }
}

/// Run `linarm serve`.
pub fn cmd_serve(a: ServeArgs) -> Result<ExitCode, LinarmError> {
    match serve(a) {
        Ok(()) => Ok(ExitCode::SUCCESS),
        Err(ServeError::Usage(m)) => {
            errln!("linarm serve: {m}");
            Ok(ExitCode::from(2))
        }
        Err(ServeError::Other(m)) => {
            errln!("linarm serve: {m}");
            Ok(ExitCode::FAILURE)
        }
    }
}

fn read_token(path: &Path) -> Result<String, ServeError> {
    let t = std::fs::read_to_string(path)
        .map_err(|e| ServeError::Usage(format!("token file {}: {e}", path.display())))?;
    let t = t.trim().to_owned();
    if t.len() < 16
        || !t
            .bytes()
            .all(|b| b.is_ascii_graphic() && b != b';' && b != b'&')
    {
        return Err(ServeError::Usage(format!(
            "token file {}: the token must be at least 16 printable characters, without ; or &",
            path.display()
        )));
    }
    Ok(t)
}

/// Create `dir` (and parents) mode 0700; an existing folder open to others is warned about.
fn private_dir(dir: &Path) -> Result<(), ServeError> {
    if !dir.exists() {
        crate::platform::create_private_dir(dir)
            .map_err(|e| ServeError::Other(format!("data folder {}: {e}", dir.display())))?;
    }
    let meta = std::fs::metadata(dir)
        .map_err(|e| ServeError::Other(format!("data folder {}: {e}", dir.display())))?;
    if !meta.is_dir() {
        return Err(ServeError::Usage(format!(
            "data folder {} is not a folder",
            dir.display()
        )));
    }
    if let Some(w) = crate::platform::private_dir_warning(dir, &meta) {
        errln!("{w}");
    }
    Ok(())
}

/// Sessions a dead server left `running`: closed as `interrupted`, summarised from their logs.
fn recover_interrupted(c: &rusqlite::Connection) -> Result<usize, String> {
    let rows = db::running_sessions(c)?;
    for row in &rows {
        let mut r = db::SessionResult {
            status: "interrupted".to_owned(),
            ..db::SessionResult::default()
        };
        match linarm_ctl::read_log(&row.log_path) {
            Ok(d) => {
                let recs = &d.records;
                r.reps = recs.iter().map(|x| i64::from(x.rep)).max().unwrap_or(0);
                r.duration_s = recs.last().map_or(0.0, |x| x.t);
                r.max_force_n = recs.iter().map(|x| x.force.abs()).fold(0.0, f64::max);
                if !recs.is_empty() {
                    r.mean_force_n =
                        Some(recs.iter().map(|x| x.force.abs()).sum::<f64>() / recs.len() as f64);
                    let lo = recs.iter().map(|x| x.x_m).fold(f64::INFINITY, f64::min);
                    let hi = recs.iter().map(|x| x.x_m).fold(f64::NEG_INFINITY, f64::max);
                    r.rom_m = Some(hi - lo);
                }
                r.fault = Some(format!(
                    "the server stopped during the session; its log holds {} records up to its \
                     last flush{}",
                    recs.len(),
                    if d.torn_tail {
                        " (a torn last line was dropped)"
                    } else {
                        ""
                    }
                ));
            }
            Err(e) => {
                r.fault = Some(format!(
                    "the server stopped during the session; its log cannot be read: {e}"
                ));
            }
        }
        db::finish_session(c, row.id, &r, None)?;
    }
    Ok(rows.len())
}

fn serve(a: ServeArgs) -> Result<(), ServeError> {
    if !(a.speed.is_finite() && (0.1..=100.0).contains(&a.speed)) {
        return Err(ServeError::Usage(format!(
            "--speed {} is outside [0.1, 100]",
            a.speed
        )));
    }
    if !(200..=30_000).contains(&a.grace_ms) {
        return Err(ServeError::Usage(format!(
            "--grace-ms {} is outside [200, 30000]",
            a.grace_ms
        )));
    }
    let (token, generated) = match (&a.token_file, a.generate_token) {
        (Some(_), true) => {
            return Err(ServeError::Usage(
                "give --token-file or --generate-token, not both".to_owned(),
            ))
        }
        (Some(p), false) => (Some(read_token(p)?), false),
        (None, true) => (Some(auth::new_token().map_err(ServeError::Other)?), true),
        (None, false) => (None, false),
    };
    if !a.bind.ip().is_loopback() && token.is_none() {
        return Err(ServeError::Usage(format!(
            "binding {} (not loopback) needs an access token: --token-file FILE or \
             --generate-token",
            a.bind
        )));
    }
    // Health data: nothing the app writes is readable by other users.
    crate::platform::private_file_creation();
    private_dir(&a.data)?;
    let log_dir = a.data.join("logs");
    private_dir(&log_dir)?;
    let mut conn = db::open(&a.data.join("linarm.sqlite3")).map_err(ServeError::Other)?;
    let _ = db::migrate(&mut conn).map_err(ServeError::Other)?;
    let n = recover_interrupted(&conn).map_err(ServeError::Other)?;
    if n > 0 {
        errln!("{n} session(s) interrupted by the last server's end: marked interrupted");
    }

    let dev = device::open(a.port.clone(), a.baud, a.lockstep, a.speed)?;
    let kind = dev.kind();
    let (tx, rx) = mpsc::channel();
    let (events, _) = tokio::sync::broadcast::channel(512);
    let shared = Arc::new(Shared {
        view: Mutex::new(DeviceView {
            kind,
            ..DeviceView::default()
        }),
        running: Mutex::new(None),
        estop_req: AtomicBool::new(false),
        estop_sent: AtomicU64::new(0),
        events,
        cmd: Mutex::new(tx),
        db: Mutex::new(conn),
        log_dir,
        token: token.clone(),
        clients: Mutex::new(std::collections::HashMap::new()),
        grace: Duration::from_millis(a.grace_ms),
        watchdog_s: a.watchdog_ms * 1e-3,
        patient: match a.sim_patient {
            SimPatient::Free => PatientSpec::Free,
            SimPatient::Reaching => PatientSpec::default(),
        },
    });

    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| ServeError::Other(format!("tokio runtime: {e}")))?;
    let listener = rt
        .block_on(tokio::net::TcpListener::bind(a.bind))
        .map_err(|e| ServeError::Other(format!("cannot listen on {}: {e}", a.bind)))?;
    let addr = listener
        .local_addr()
        .map_err(|e| ServeError::Other(e.to_string()))?;

    let sh = Arc::clone(&shared);
    let dev_thread = std::thread::Builder::new()
        .name("linarm-device".to_owned())
        .spawn(move || device::run(dev, sh, rx))
        .map_err(|e| ServeError::Other(format!("device thread: {e}")))?;

    outln!("serving on http://{addr}/");
    if let (Some(t), true) = (&token, generated) {
        outln!("access token (shown once): {t}");
        outln!("open: http://{addr}/therapist?token={t}");
    }
    errln!(
        "therapist: http://{addr}/therapist   patient: http://{addr}/   data: {}",
        a.data.display()
    );

    let app = router(Arc::clone(&shared));
    let served = rt.block_on(async move {
        axum::serve(listener, app)
            .with_graceful_shutdown(shutdown_signal())
            .await
    });
    // Stop a running session safely, then the device thread.
    if let Some(r) = shared.running() {
        r.stop.store(true, Ordering::SeqCst);
    }
    let _ = shared.send(device::DevCmd::Shutdown);
    let _ = dev_thread.join();
    rt.shutdown_timeout(Duration::from_secs(1));
    served.map_err(|e| ServeError::Other(format!("server: {e}")))
}

async fn shutdown_signal() {
    tokio::select! {
        _ = tokio::signal::ctrl_c() => {}
        () = crate::platform::terminate_requested() => {}
    }
}

/// The routes.
fn router(shared: Arc<Shared>) -> Router {
    Router::new()
        .route("/", get(assets::patient_page))
        .route("/therapist", get(assets::therapist_page))
        .route("/assets/{name}", get(assets::asset))
        .route("/api/status", get(api::get_status))
        .route(
            "/api/sessions",
            get(api::list_sessions).post(api::start_session),
        )
        .route("/api/sessions/{id}", get(api::get_session))
        .route("/api/sessions/{id}/log.csv", get(api::session_log))
        .route("/api/sessions/{id}/trace", get(api::session_trace))
        .route("/api/stop", post(api::stop))
        .route("/api/estop", post(api::estop))
        .route("/api/estop/clear", post(api::clear_estop))
        .route("/api/patients", get(api::list_patients))
        .route(
            "/api/programmes",
            get(api::list_programmes).post(api::create_programme),
        )
        .route(
            "/api/programmes/{id}",
            get(api::get_programme)
                .put(api::update_programme)
                .delete(api::archive_programme),
        )
        .route("/ws", get(ws::upgrade))
        .fallback(assets::not_found)
        .layer(DefaultBodyLimit::max(api::MAX_BODY))
        .layer(axum::middleware::from_fn_with_state(
            Arc::clone(&shared),
            auth::guard,
        ))
        .with_state(shared)
}
