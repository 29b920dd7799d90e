//! The JSON API (`docs/app.md`): status, sessions (start, stop, e-stop, history, logs) and
//! programmes. Every parameter is validated here against the runner's limits
//! ([`ExerciseSpec::validate`]) whatever the page sent; an invalid request changes nothing.

use super::db;
use super::device::{device_faults, DevCmd, Job};
use super::state::{Running, Shared};
use axum::body::{Body, Bytes};
use axum::extract::rejection::BytesRejection;
use axum::extract::{Path, Query, State};
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use linarm_ctl::runner::MAX_REPS;
use linarm_ctl::{ExerciseKind, ExerciseSpec, LinarmError, Mode, RunOptions};
use serde::Deserialize;
use serde_json::{json, Value};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// The largest request body accepted. Unit: \[byte\].
pub const MAX_BODY: usize = 16 * 1024;

/// An API error: a status and `{"error": "..."}`.
#[derive(Debug)]
pub struct ApiError(pub StatusCode, pub String);

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        (self.0, Json(json!({ "error": self.1 }))).into_response()
    }
}

impl ApiError {
    fn bad(msg: impl Into<String>) -> Self {
        Self(StatusCode::BAD_REQUEST, msg.into())
    }
    fn unprocessable(msg: impl Into<String>) -> Self {
        Self(StatusCode::UNPROCESSABLE_ENTITY, msg.into())
    }
    fn conflict(msg: impl Into<String>) -> Self {
        Self(StatusCode::CONFLICT, msg.into())
    }
    fn not_found(msg: impl Into<String>) -> Self {
        Self(StatusCode::NOT_FOUND, msg.into())
    }
    fn internal(msg: impl Into<String>) -> Self {
        Self(StatusCode::INTERNAL_SERVER_ERROR, msg.into())
    }
}

type ApiResult<T> = Result<T, ApiError>;
type St = State<Arc<Shared>>;

/// Parse a JSON body (the content type was checked by the CSRF layer).
fn parse<T: serde::de::DeserializeOwned>(body: Result<Bytes, BytesRejection>) -> ApiResult<T> {
    let body = body.map_err(|r| {
        let status = r.status();
        if status == StatusCode::PAYLOAD_TOO_LARGE {
            ApiError(
                status,
                format!("the request body is larger than {MAX_BODY} bytes"),
            )
        } else {
            ApiError(status, format!("the request body could not be read: {r}"))
        }
    })?;
    if body.len() > MAX_BODY {
        return Err(ApiError(
            StatusCode::PAYLOAD_TOO_LARGE,
            format!("the request body is larger than {MAX_BODY} bytes"),
        ));
    }
    serde_json::from_slice(&body).map_err(|e| ApiError::bad(format!("invalid JSON body: {e}")))
}

/// An exercise as the API takes it (every field optional: the runner's defaults fill in).
#[derive(Deserialize, Debug, Default, Clone)]
#[serde(deny_unknown_fields)]
pub struct ExerciseIn {
    /// `reaching` or `hand_to_mouth`.
    pub kind: Option<String>,
    /// `assistive`, `resistive`, `passive` or `corrective`.
    pub mode: Option<String>,
    /// Stiffness \[N/m\].
    pub k_d: Option<f64>,
    /// Start of the movement \[m\].
    pub start: Option<f64>,
    /// Goal \[m\].
    pub goal: Option<f64>,
    /// Duration of one movement (the speed) \[s\].
    pub t_move: Option<f64>,
    /// Repetitions.
    pub reps: Option<i64>,
    /// Rest after each repetition \[s\].
    pub rest: Option<f64>,
    /// Corrective corridor half-width \[m\].
    pub corridor: Option<f64>,
    /// Hold before the first movement \[s\].
    pub lead_in: Option<f64>,
}

const KINDS: &str = "reaching, hand_to_mouth (bilateral mirror needs two devices and is not \
                     offered by this app)";

/// Build and validate the exercise: 400 for names that do not exist, 422 with the parameter and
/// its limit for values outside the device's limits.
pub fn exercise_spec(e: &ExerciseIn) -> ApiResult<ExerciseSpec> {
    let d = ExerciseSpec::default();
    let kind = match e.kind.as_deref() {
        None => d.kind,
        Some(k) => k
            .parse::<ExerciseKind>()
            .map_err(|_| ApiError::bad(format!("kind {k:?} is not one of {KINDS}")))?,
    };
    let mode = match e.mode.as_deref() {
        None => d.mode,
        Some(m) => m.parse::<Mode>().map_err(|_| {
            ApiError::bad(format!(
                "mode {m:?} is not one of passive, assistive, resistive, corrective"
            ))
        })?,
    };
    let reps = match e.reps {
        None => d.reps,
        Some(r) => u32::try_from(r)
            .ok()
            .filter(|r| (1..=MAX_REPS).contains(r))
            .ok_or_else(|| {
                ApiError::unprocessable(format!(
                    "reps = {r} is outside [1, {MAX_REPS}]: a bounded session"
                ))
            })?,
    };
    let spec = ExerciseSpec {
        kind,
        mode,
        k_d: e.k_d.unwrap_or(d.k_d),
        reps,
        start: e.start.unwrap_or(d.start),
        goal: e.goal.unwrap_or(d.goal),
        t_move: e.t_move.unwrap_or(d.t_move),
        corridor: e.corridor.unwrap_or(d.corridor),
        rest: e.rest.unwrap_or(d.rest),
        lead_in: e.lead_in.unwrap_or(d.lead_in),
    };
    spec.validate().map_err(|err| match err {
        LinarmError::OutOfRange { .. } | LinarmError::ExerciseParameter { .. } => {
            ApiError::unprocessable(err.to_string())
        }
        other => ApiError::bad(other.to_string()),
    })?;
    Ok(spec)
}

/// The exercise as stored and shown (every field explicit).
pub fn spec_json(s: &ExerciseSpec) -> Value {
    json!({
        "kind": s.kind.name(),
        "mode": s.mode.name(),
        "k_d": s.k_d,
        "start": s.start,
        "goal": s.goal,
        "t_move": s.t_move,
        "reps": s.reps,
        "rest": s.rest,
        "corridor": s.corridor,
        "lead_in": s.lead_in,
    })
}

/// A pseudonymous patient id: 1–32 of `A–Z a–z 0–9 _ -` (no names needed, none wanted).
pub fn check_patient(p: &str) -> ApiResult<()> {
    if !p.is_empty()
        && p.len() <= 32
        && p.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
    {
        Ok(())
    } else {
        Err(ApiError::unprocessable(format!(
            "patient {p:?} is not a pseudonymous id: 1 to 32 of A-Z a-z 0-9 _ -"
        )))
    }
}

/// The status object (`GET /api/status` and the WebSocket's `status` messages).
pub fn status_json(sh: &Shared) -> Value {
    let v = sh.view();
    let running = sh.running();
    let mut faults = device_faults(v.fault_code);
    if v.estop && !faults.iter().any(|f| f["name"] == "ESTOP") {
        faults.push(json!({
            "name": "ESTOP",
            "meaning": "the e-stop is latched",
            "action": "make the patient and the device safe, then clear the e-stop (the \
                       operator's explicit action); a new session enables the device again",
        }));
    }
    json!({
        "device": {
            "kind": v.kind,
            "connected": v.connected,
            "homed": v.homed,
            "enabled": v.enabled,
            "estop": v.estop,
            "faults": faults,
            "link_error": v.link_error,
            "x": v.x_m,
        },
        "session": running.map(|r| json!({
            "id": r.id,
            "patient": r.patient,
            "reps": r.reps,
            "rep": r.rep,
            "t": r.t,
            "phase": if r.started { "exercise" } else { "homing" },
            "spec": r.spec,
        })),
    })
}

/// `GET /api/status`.
pub async fn get_status(State(sh): St) -> Json<Value> {
    Json(status_json(&sh))
}

/// The body of `POST /api/sessions`.
#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
pub struct StartIn {
    /// The patient (required unless `programme` is given).
    pub patient: Option<String>,
    /// Run this stored programme.
    pub programme: Option<i64>,
    /// The WebSocket client id of the page that starts it: losing that page stops the session.
    pub client: Option<String>,
    /// The exercise's fields (when no programme is given), as in [`ExerciseIn`].
    pub kind: Option<String>,
    /// Mode.
    pub mode: Option<String>,
    /// Stiffness \[N/m\].
    pub k_d: Option<f64>,
    /// Start \[m\].
    pub start: Option<f64>,
    /// Goal \[m\].
    pub goal: Option<f64>,
    /// Movement duration \[s\].
    pub t_move: Option<f64>,
    /// Repetitions.
    pub reps: Option<i64>,
    /// Rest \[s\].
    pub rest: Option<f64>,
    /// Corridor \[m\].
    pub corridor: Option<f64>,
    /// Lead-in \[s\].
    pub lead_in: Option<f64>,
}

impl StartIn {
    fn exercise(&self) -> ExerciseIn {
        ExerciseIn {
            kind: self.kind.clone(),
            mode: self.mode.clone(),
            k_d: self.k_d,
            start: self.start,
            goal: self.goal,
            t_move: self.t_move,
            reps: self.reps,
            rest: self.rest,
            corridor: self.corridor,
            lead_in: self.lead_in,
        }
    }
}

/// `POST /api/sessions`: validate, record, start. 201 `{"id": N}`.
pub async fn start_session(
    State(sh): St,
    body: Result<Bytes, BytesRejection>,
) -> ApiResult<Response> {
    let req: StartIn = parse(body)?;
    let (patient, programme, spec) = match req.programme {
        Some(pid) => {
            let e = req.exercise();
            let has_fields = [e.kind.is_some(), e.mode.is_some(), e.reps.is_some()]
                .into_iter()
                .chain(
                    [
                        e.k_d, e.start, e.goal, e.t_move, e.rest, e.corridor, e.lead_in,
                    ]
                    .map(|v| v.is_some()),
                )
                .any(|b| b);
            if has_fields || req.patient.is_some() {
                return Err(ApiError::bad(
                    "give either a programme or a patient and the exercise's fields, not both",
                ));
            }
            let p = sh
                .with_db(|c| db::programme(c, pid))
                .map_err(ApiError::internal)?
                .ok_or_else(|| ApiError::not_found(format!("no programme {pid}")))?;
            if p.archived {
                return Err(ApiError::conflict(format!("programme {pid} is archived")));
            }
            let stored: ExerciseIn = serde_json::from_value(p.spec.clone())
                .map_err(|e| ApiError::internal(format!("stored programme {pid}: {e}")))?;
            (p.patient, Some(pid), exercise_spec(&stored)?)
        }
        None => {
            let patient = req
                .patient
                .clone()
                .ok_or_else(|| ApiError::bad("patient is missing (a pseudonymous id)"))?;
            (patient, None, exercise_spec(&req.exercise())?)
        }
    };
    check_patient(&patient)?;
    if let Some(c) = &req.client {
        if c.is_empty() || c.len() > 64 || !c.bytes().all(|b| b.is_ascii_alphanumeric()) {
            return Err(ApiError::bad("client is not a WebSocket client id"));
        }
    }
    let opts = RunOptions {
        state_watchdog: sh.watchdog_s,
        log: None,
        program: format!("linarm serve {}", env!("CARGO_PKG_VERSION")),
        patient: sh.patient,
        ..RunOptions::default()
    };
    opts.validate()
        .map_err(|e| ApiError::unprocessable(e.to_string()))?;
    if sh.view().estop {
        return Err(ApiError::conflict(
            "the e-stop is latched: make the patient and the device safe, then clear it \
             (POST /api/estop/clear) before a new session",
        ));
    }
    // One session at a time: claim the slot and record the session under one lock (the control
    // thread only ever try-locks it).
    let stop = Arc::new(AtomicBool::new(false));
    let sj = spec_json(&spec);
    let claimed = sh.with_running(|r| {
        if r.is_some() {
            return Err(ApiError::conflict(
                "a session is running: stop it first (one device, one session at a time)",
            ));
        }
        let (id, log) = sh
            .with_db(|c| db::insert_session(c, &patient, programme, &sj, &sh.log_dir))
            .map_err(ApiError::internal)?;
        *r = Some(Running {
            id,
            patient: patient.clone(),
            reps: spec.reps,
            stop: stop.clone(),
            client: req.client.clone(),
            t: 0.0,
            rep: 0,
            started: false,
            spec: sj.clone(),
        });
        Ok((id, log))
    });
    let (id, log) = claimed?;
    let job = Job {
        id,
        spec,
        opts: RunOptions {
            log: Some(log),
            ..opts
        },
        stop,
    };
    if let Err(e) = sh.send(DevCmd::Start(Box::new(job))) {
        sh.with_running(|r| *r = None);
        return Err(ApiError::internal(e));
    }
    Ok((
        StatusCode::CREATED,
        [(header::LOCATION, format!("/api/sessions/{id}"))],
        Json(json!({ "id": id, "spec": sj })),
    )
        .into_response())
}

/// `POST /api/stop`: stop the running session safely (hold, disable, log synced).
pub async fn stop(State(sh): St) -> ApiResult<Json<Value>> {
    match sh.running() {
        Some(r) => {
            r.stop.store(true, Ordering::SeqCst);
            sh.event(&format!(
                "{{\"type\":\"stop_requested\",\"session\":{}}}",
                r.id
            ));
            Ok(Json(json!({ "stopping": r.id })))
        }
        None => Err(ApiError::conflict("no session is running")),
    }
}

/// `POST /api/estop`: latch the device's e-stop (at the next tick of a running session, or at
/// once when idle). Answers once the device thread has sent it.
pub async fn estop(State(sh): St) -> ApiResult<Json<Value>> {
    let before = sh.estop_sent.load(Ordering::SeqCst);
    sh.estop_req.store(true, Ordering::SeqCst);
    sh.event("{\"type\":\"estop\"}");
    for _ in 0..200 {
        if sh.estop_sent.load(Ordering::SeqCst) > before {
            return Ok(Json(json!({ "estop": "sent" })));
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    Err(ApiError(
        StatusCode::SERVICE_UNAVAILABLE,
        "the e-stop request is pending but the device thread has not sent it within 2 s: \
         use the device's hardware e-stop"
            .to_owned(),
    ))
}

/// `POST /api/estop/clear`: the operator's explicit action that leaves a latched e-stop
/// (answers the device's challenge). The device stays disabled; the next session enables it.
pub async fn clear_estop(State(sh): St) -> ApiResult<Json<Value>> {
    if sh.running().is_some() {
        return Err(ApiError::conflict(
            "a session is running: it ends on the e-stop first",
        ));
    }
    let (tx, rx) = std::sync::mpsc::channel();
    sh.send(DevCmd::ClearEstop(tx))
        .map_err(ApiError::internal)?;
    let r = tokio::task::spawn_blocking(move || rx.recv_timeout(Duration::from_secs(5)))
        .await
        .map_err(|e| ApiError::internal(e.to_string()))?;
    match r {
        Ok(Ok(())) => {}
        Ok(Err(e)) => return Err(ApiError(StatusCode::BAD_GATEWAY, e)),
        Err(_) => return Err(ApiError::internal("the device thread did not answer")),
    }
    // Let the device answer: wait (bounded) for a state without the e-stop.
    for _ in 0..100 {
        if !sh.view().estop {
            sh.event("{\"type\":\"estop_cleared\"}");
            return Ok(Json(json!({ "estop": "cleared" })));
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    Err(ApiError(
        StatusCode::BAD_GATEWAY,
        "the device still reports the e-stop latched after the clear: check the hardware \
         e-stop button is released, then clear again"
            .to_owned(),
    ))
}

/// `?patient=`.
#[derive(Deserialize, Debug, Default)]
pub struct PatientQuery {
    /// Only this patient.
    pub patient: Option<String>,
    /// Include archived programmes.
    #[serde(default)]
    pub archived: bool,
}

/// `GET /api/sessions[?patient=P]`.
pub async fn list_sessions(State(sh): St, Query(q): Query<PatientQuery>) -> ApiResult<Json<Value>> {
    let rows = sh
        .with_db(|c| db::sessions(c, q.patient.as_deref()))
        .map_err(ApiError::internal)?;
    Ok(Json(json!(rows)))
}

fn session_row(sh: &Shared, id: i64) -> ApiResult<db::SessionRow> {
    sh.with_db(|c| db::session(c, id))
        .map_err(ApiError::internal)?
        .ok_or_else(|| ApiError::not_found(format!("no session {id}")))
}

/// `GET /api/sessions/{id}`.
pub async fn get_session(State(sh): St, Path(id): Path<i64>) -> ApiResult<Json<Value>> {
    Ok(Json(json!(session_row(&sh, id)?)))
}

/// `GET /api/sessions/{id}/log.csv`: the raw crash-safe log, streamed.
pub async fn session_log(State(sh): St, Path(id): Path<i64>) -> ApiResult<Response> {
    let row = session_row(&sh, id)?;
    let file = tokio::fs::File::open(&row.log_path)
        .await
        .map_err(|e| ApiError::not_found(format!("session {id} has no log ({e})")))?;
    let stream = tokio_util::io::ReaderStream::new(file);
    Ok((
        [
            (header::CONTENT_TYPE, "text/csv; charset=utf-8".to_owned()),
            (
                header::CONTENT_DISPOSITION,
                format!("attachment; filename=\"linarm-session-{id}.csv\""),
            ),
        ],
        Body::from_stream(stream),
    )
        .into_response())
}

/// `GET /api/sessions/{id}/trace`: the log decimated to at most 1500 points, for plots.
pub async fn session_trace(State(sh): St, Path(id): Path<i64>) -> ApiResult<Json<Value>> {
    let row = session_row(&sh, id)?;
    let path = row.log_path.clone();
    let data = tokio::task::spawn_blocking(move || linarm_ctl::read_log(&path))
        .await
        .map_err(|e| ApiError::internal(e.to_string()))?
        .map_err(|e| ApiError::not_found(format!("session {id}: the log cannot be read: {e}")))?;
    let n = data.records.len();
    let step = n.div_ceil(1500).max(1);
    let mut t = Vec::new();
    let mut x = Vec::new();
    let mut x_ref = Vec::new();
    let mut force = Vec::new();
    let mut k = Vec::new();
    for r in data.records.iter().step_by(step) {
        t.push(r.t);
        x.push(r.x_m);
        x_ref.push(r.x_ref);
        force.push(r.force);
        k.push(r.k_d);
    }
    let finite = |v: Vec<f64>| -> Vec<Option<f64>> {
        v.into_iter().map(|x| x.is_finite().then_some(x)).collect()
    };
    Ok(Json(json!({
        "id": id,
        "records": n,
        "complete": data.complete,
        "torn_tail": data.torn_tail,
        "faults": data.faults.iter().map(|f| json!({"t": f.t, "name": f.name, "detail": f.detail})).collect::<Vec<_>>(),
        "notes": data.notes,
        "t": finite(t), "x": finite(x), "x_ref": finite(x_ref), "force": finite(force), "k": finite(k),
    })))
}

/// `GET /api/patients`.
pub async fn list_patients(State(sh): St) -> ApiResult<Json<Value>> {
    let rows = sh.with_db(db::patients).map_err(ApiError::internal)?;
    Ok(Json(json!(rows)))
}

/// A programme as the API takes it.
#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct ProgrammeIn {
    /// The patient it is for.
    pub patient: String,
    /// Its name (1–80 characters).
    pub name: String,
    /// The exercise.
    pub exercise: ExerciseIn,
}

fn checked_programme(p: &ProgrammeIn) -> ApiResult<Value> {
    check_patient(&p.patient)?;
    let name = p.name.trim();
    if name.is_empty() || name.chars().count() > 80 || name.chars().any(char::is_control) {
        return Err(ApiError::unprocessable(
            "name must be 1 to 80 printable characters",
        ));
    }
    Ok(spec_json(&exercise_spec(&p.exercise)?))
}

/// `GET /api/programmes[?patient=P&archived=true]`.
pub async fn list_programmes(
    State(sh): St,
    Query(q): Query<PatientQuery>,
) -> ApiResult<Json<Value>> {
    let rows = sh
        .with_db(|c| db::programmes(c, q.patient.as_deref(), q.archived))
        .map_err(ApiError::internal)?;
    Ok(Json(json!(rows)))
}

/// `POST /api/programmes`: 201 with the stored programme.
pub async fn create_programme(
    State(sh): St,
    body: Result<Bytes, BytesRejection>,
) -> ApiResult<Response> {
    let p: ProgrammeIn = parse(body)?;
    let spec = checked_programme(&p)?;
    let row = sh
        .with_db(|c| {
            let id = db::insert_programme(c, &p.patient, p.name.trim(), &spec)?;
            db::programme(c, id)
        })
        .map_err(ApiError::internal)?;
    Ok((StatusCode::CREATED, Json(json!(row))).into_response())
}

/// `GET /api/programmes/{id}`.
pub async fn get_programme(State(sh): St, Path(id): Path<i64>) -> ApiResult<Json<Value>> {
    let row = sh
        .with_db(|c| db::programme(c, id))
        .map_err(ApiError::internal)?
        .ok_or_else(|| ApiError::not_found(format!("no programme {id}")))?;
    Ok(Json(json!(row)))
}

/// `PUT /api/programmes/{id}`.
pub async fn update_programme(
    State(sh): St,
    Path(id): Path<i64>,
    body: Result<Bytes, BytesRejection>,
) -> ApiResult<Json<Value>> {
    let p: ProgrammeIn = parse(body)?;
    let spec = checked_programme(&p)?;
    let row = sh
        .with_db(|c| {
            if db::update_programme(c, id, &p.patient, p.name.trim(), &spec)? {
                db::programme(c, id)
            } else {
                Ok(None)
            }
        })
        .map_err(ApiError::internal)?
        .ok_or_else(|| ApiError::not_found(format!("no programme {id}")))?;
    Ok(Json(json!(row)))
}

/// `DELETE /api/programmes/{id}`: archives it (nothing is ever deleted by the app).
pub async fn archive_programme(State(sh): St, Path(id): Path<i64>) -> ApiResult<Json<Value>> {
    if sh
        .with_db(|c| db::archive_programme(c, id))
        .map_err(ApiError::internal)?
    {
        Ok(Json(json!({ "archived": id })))
    } else {
        Err(ApiError::not_found(format!("no programme {id}")))
    }
}
