//! What the HTTP handlers, the WebSocket tasks and the device thread share.

use super::device::DevCmd;
use rusqlite::Connection;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64};
use std::sync::{mpsc, Arc, Mutex};
use std::time::Duration;
use tokio::sync::broadcast;

/// The device as last seen.
#[derive(Clone, Debug, Default)]
pub struct DeviceView {
    /// What the device is.
    pub kind: String,
    /// A state arrived recently.
    pub connected: bool,
    /// Homed.
    pub homed: bool,
    /// Motors enabled.
    pub enabled: bool,
    /// E-stop latched.
    pub estop: bool,
    /// The device's fault word (0: none).
    pub fault_code: u16,
    /// Handle position. Unit: \[m\].
    pub x_m: Option<f64>,
    /// Device time. Unit: \[s\].
    pub t_device: f64,
    /// Why the link is down, if it is.
    pub link_error: Option<String>,
}

/// The running session.
#[derive(Clone, Debug)]
pub struct Running {
    /// Its id.
    pub id: i64,
    /// The patient.
    pub patient: String,
    /// Repetitions asked for.
    pub reps: u32,
    /// Its stop flag (the runner's).
    pub stop: Arc<AtomicBool>,
    /// The WebSocket client (page) that started it, if any: losing it stops the session.
    pub client: Option<String>,
    /// Session time. Unit: \[s\].
    pub t: f64,
    /// Current repetition.
    pub rep: u32,
    /// The exercise has begun (homing done).
    pub started: bool,
    /// The exercise (the API's programme object).
    pub spec: serde_json::Value,
}

/// Shared state.
pub struct Shared {
    /// The device as last seen.
    pub view: Mutex<DeviceView>,
    /// The running session.
    pub running: Mutex<Option<Running>>,
    /// The operator asked for an e-stop (the device thread sends it and lowers the flag).
    pub estop_req: AtomicBool,
    /// How many e-stops were sent to the device.
    pub estop_sent: AtomicU64,
    /// Telemetry and events, as JSON text, to every WebSocket.
    pub events: broadcast::Sender<Arc<str>>,
    /// Commands to the device thread.
    pub cmd: Mutex<mpsc::Sender<DevCmd>>,
    /// The database.
    pub db: Mutex<Connection>,
    /// Where the session logs go.
    pub log_dir: PathBuf,
    /// The access token (required on every request when set).
    pub token: Option<String>,
    /// Live WebSocket connections per client id.
    pub clients: Mutex<HashMap<String, usize>>,
    /// How long a session outlives the loss of its page's WebSocket.
    pub grace: Duration,
    /// Host state watchdog for sessions. Unit: \[s\].
    pub watchdog_s: f64,
    /// The simulated patient (simulators only).
    pub patient: linarm_ctl::PatientSpec,
}

impl Shared {
    /// A copy of the device view (never poisoned: a poisoned lock is read through).
    pub fn view(&self) -> DeviceView {
        match self.view.lock() {
            Ok(g) => g.clone(),
            Err(p) => p.into_inner().clone(),
        }
    }
    /// Replace the device view.
    pub fn set_view(&self, v: DeviceView) {
        match self.view.lock() {
            Ok(mut g) => *g = v,
            Err(p) => *p.into_inner() = v,
        }
    }
    /// The running session, if any.
    pub fn running(&self) -> Option<Running> {
        match self.running.lock() {
            Ok(g) => g.clone(),
            Err(p) => p.into_inner().clone(),
        }
    }
    /// Run `f` on the running-session slot.
    pub fn with_running<R>(&self, f: impl FnOnce(&mut Option<Running>) -> R) -> R {
        match self.running.lock() {
            Ok(mut g) => f(&mut g),
            Err(p) => f(&mut p.into_inner()),
        }
    }
    /// Progress from the control thread: never blocks (skipped if the lock is taken).
    pub fn note_progress(&self, id: i64, t: f64, rep: u32) {
        if let Ok(mut g) = self.running.try_lock() {
            if let Some(r) = g.as_mut().filter(|r| r.id == id) {
                r.t = t;
                r.rep = rep;
                r.started = true;
            }
        }
    }
    /// The session ended.
    pub fn end_session(&self, id: i64) {
        self.with_running(|r| {
            if r.as_ref().is_some_and(|r| r.id == id) {
                *r = None;
            }
        });
    }
    /// Broadcast an event (JSON text) to every WebSocket.
    pub fn event(&self, json: &str) {
        let _ = self.events.send(Arc::from(json));
    }
    /// Run `f` with the database.
    pub fn with_db<R>(
        &self,
        f: impl FnOnce(&Connection) -> Result<R, String>,
    ) -> Result<R, String> {
        match self.db.lock() {
            Ok(g) => f(&g),
            Err(p) => f(&p.into_inner()),
        }
    }
    /// Send a command to the device thread.
    pub fn send(&self, c: DevCmd) -> Result<(), String> {
        let g = match self.cmd.lock() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        };
        g.send(c)
            .map_err(|_| "the device thread has stopped".to_owned())
    }
}
