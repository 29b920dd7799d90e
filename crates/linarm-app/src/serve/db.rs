//! The app's SQLite database: patients (pseudonymous ids), programmes and session summaries, each
//! session pointing at its crash-safe CSV log (the raw record). One file, `linarm.sqlite3`, in
//! the data folder.
//!
//! Schema migrations are versioned by `PRAGMA user_version`: [`MIGRATIONS`]`[i]` takes a database
//! from version `i` to `i + 1`, each in one transaction. A database newer than this program is
//! refused (never downgraded). Nothing is ever deleted: an archived programme keeps its row.

use rusqlite::{params, Connection, OptionalExtension};
use serde::Serialize;
use std::path::Path;

/// The migrations, in order (version i → i + 1).
pub const MIGRATIONS: &[&str] = &[
    // 1: the tables.
    "CREATE TABLE patients (
         id TEXT PRIMARY KEY,
         created_unix INTEGER NOT NULL
     );
     CREATE TABLE programmes (
         id INTEGER PRIMARY KEY,
         patient_id TEXT NOT NULL REFERENCES patients(id),
         name TEXT NOT NULL,
         spec_json TEXT NOT NULL,
         created_unix INTEGER NOT NULL,
         updated_unix INTEGER NOT NULL,
         archived INTEGER NOT NULL DEFAULT 0
     );
     CREATE TABLE sessions (
         id INTEGER PRIMARY KEY,
         patient_id TEXT NOT NULL REFERENCES patients(id),
         programme_id INTEGER REFERENCES programmes(id),
         spec_json TEXT NOT NULL,
         log_path TEXT NOT NULL,
         started_unix INTEGER NOT NULL,
         ended_unix INTEGER,
         status TEXT NOT NULL,
         fault TEXT,
         reps INTEGER,
         duration_s REAL,
         max_force_n REAL,
         mean_force_n REAL,
         rom_m REAL
     );",
    // 2: the history is read per patient.
    "CREATE INDEX sessions_by_patient ON sessions(patient_id, id);
     CREATE INDEX programmes_by_patient ON programmes(patient_id, id);",
];

/// The schema version this program writes.
pub fn schema_version() -> i64 {
    i64::try_from(MIGRATIONS.len()).unwrap_or(i64::MAX)
}

/// A database error, as text (the API shows it).
pub type DbResult<T> = Result<T, String>;

fn e(err: rusqlite::Error) -> String {
    format!("database: {err}")
}

/// Open (creating) the database at `path` and migrate it to [`schema_version`].
pub fn open(path: &Path) -> DbResult<Connection> {
    let mut c = Connection::open(path).map_err(e)?;
    c.pragma_update(None, "journal_mode", "WAL").map_err(e)?;
    c.pragma_update(None, "synchronous", "FULL").map_err(e)?;
    c.pragma_update(None, "foreign_keys", true).map_err(e)?;
    migrate(&mut c)?;
    Ok(c)
}

/// Apply the migrations `c` lacks; refuse a database newer than this program.
pub fn migrate(c: &mut Connection) -> DbResult<i64> {
    let v: i64 = c
        .pragma_query_value(None, "user_version", |r| r.get(0))
        .map_err(e)?;
    if v > schema_version() {
        return Err(format!(
            "the database is schema version {v}, newer than this program's {}: use a newer linarm",
            schema_version()
        ));
    }
    for (i, sql) in MIGRATIONS
        .iter()
        .enumerate()
        .skip(usize::try_from(v).unwrap_or(0))
    {
        let tx = c.transaction().map_err(e)?;
        tx.execute_batch(sql).map_err(e)?;
        tx.pragma_update(None, "user_version", i + 1).map_err(e)?;
        tx.commit().map_err(e)?;
    }
    Ok(schema_version())
}

/// Seconds since the epoch.
pub fn unix_now() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_secs()).unwrap_or(0))
}

/// Make sure the patient exists.
pub fn ensure_patient(c: &Connection, id: &str) -> DbResult<()> {
    c.execute(
        "INSERT OR IGNORE INTO patients (id, created_unix) VALUES (?1, ?2)",
        params![id, unix_now()],
    )
    .map_err(e)?;
    Ok(())
}

/// A patient and how many sessions they have.
#[derive(Serialize, Debug, Clone)]
pub struct PatientRow {
    /// The pseudonymous id.
    pub id: String,
    /// Sessions recorded.
    pub sessions: i64,
}

/// Every patient.
pub fn patients(c: &Connection) -> DbResult<Vec<PatientRow>> {
    let mut st = c
        .prepare(
            "SELECT p.id, (SELECT COUNT(*) FROM sessions s WHERE s.patient_id = p.id)
             FROM patients p ORDER BY p.id",
        )
        .map_err(e)?;
    let rows = st
        .query_map([], |r| {
            Ok(PatientRow {
                id: r.get(0)?,
                sessions: r.get(1)?,
            })
        })
        .map_err(e)?;
    rows.collect::<Result<Vec<_>, _>>().map_err(e)
}

/// A stored programme.
#[derive(Serialize, Debug, Clone)]
pub struct ProgrammeRow {
    /// Its id.
    pub id: i64,
    /// The patient it is for.
    pub patient: String,
    /// Its name.
    pub name: String,
    /// The exercise (the API's programme object).
    pub spec: serde_json::Value,
    /// Created, unix seconds.
    pub created_unix: i64,
    /// Last changed, unix seconds.
    pub updated_unix: i64,
    /// Archived (hidden from the pickers, never deleted).
    pub archived: bool,
}

fn programme_from_row(r: &rusqlite::Row<'_>) -> rusqlite::Result<ProgrammeRow> {
    let spec: String = r.get(3)?;
    Ok(ProgrammeRow {
        id: r.get(0)?,
        patient: r.get(1)?,
        name: r.get(2)?,
        spec: serde_json::from_str(&spec).unwrap_or(serde_json::Value::Null),
        created_unix: r.get(4)?,
        updated_unix: r.get(5)?,
        archived: r.get::<_, i64>(6)? != 0,
    })
}

const PROGRAMME_COLS: &str =
    "id, patient_id, name, spec_json, created_unix, updated_unix, archived";

/// Insert a programme; returns its id.
pub fn insert_programme(
    c: &Connection,
    patient: &str,
    name: &str,
    spec: &serde_json::Value,
) -> DbResult<i64> {
    ensure_patient(c, patient)?;
    let now = unix_now();
    c.execute(
        "INSERT INTO programmes (patient_id, name, spec_json, created_unix, updated_unix)
         VALUES (?1, ?2, ?3, ?4, ?4)",
        params![patient, name, spec.to_string(), now],
    )
    .map_err(e)?;
    Ok(c.last_insert_rowid())
}

/// Replace a programme's name and exercise; `false` if there is none with that id.
pub fn update_programme(
    c: &Connection,
    id: i64,
    patient: &str,
    name: &str,
    spec: &serde_json::Value,
) -> DbResult<bool> {
    ensure_patient(c, patient)?;
    let n = c
        .execute(
            "UPDATE programmes SET patient_id = ?2, name = ?3, spec_json = ?4, updated_unix = ?5
             WHERE id = ?1",
            params![id, patient, name, spec.to_string(), unix_now()],
        )
        .map_err(e)?;
    Ok(n > 0)
}

/// Archive a programme (the row stays); `false` if there is none with that id.
pub fn archive_programme(c: &Connection, id: i64) -> DbResult<bool> {
    let n = c
        .execute(
            "UPDATE programmes SET archived = 1, updated_unix = ?2 WHERE id = ?1",
            params![id, unix_now()],
        )
        .map_err(e)?;
    Ok(n > 0)
}

/// One programme.
pub fn programme(c: &Connection, id: i64) -> DbResult<Option<ProgrammeRow>> {
    c.query_row(
        &format!("SELECT {PROGRAMME_COLS} FROM programmes WHERE id = ?1"),
        params![id],
        programme_from_row,
    )
    .optional()
    .map_err(e)
}

/// Programmes, newest first; of one patient if given; archived ones only if asked.
pub fn programmes(
    c: &Connection,
    patient: Option<&str>,
    archived: bool,
) -> DbResult<Vec<ProgrammeRow>> {
    let mut st = c
        .prepare(&format!(
            "SELECT {PROGRAMME_COLS} FROM programmes
             WHERE (?1 IS NULL OR patient_id = ?1) AND (?2 OR archived = 0)
             ORDER BY id DESC"
        ))
        .map_err(e)?;
    let rows = st
        .query_map(params![patient, archived], programme_from_row)
        .map_err(e)?;
    rows.collect::<Result<Vec<_>, _>>().map_err(e)
}

/// A session's summary row.
#[derive(Serialize, Debug, Clone, Default)]
pub struct SessionRow {
    /// Its id.
    pub id: i64,
    /// The patient.
    pub patient: String,
    /// The programme it ran, if any.
    pub programme: Option<i64>,
    /// The exercise that ran (the API's programme object).
    pub spec: serde_json::Value,
    /// Its crash-safe CSV log.
    pub log_path: String,
    /// Started, unix seconds.
    pub started_unix: i64,
    /// Ended, unix seconds (none while running or when interrupted).
    pub ended_unix: Option<i64>,
    /// `running`, `completed`, `stopped`, `faulted`, `estop`, `time_limit`, `failed` (never
    /// started: homing refused, …) or `interrupted` (the server died during it).
    pub status: String,
    /// The fault by name with what to do, if it ended with one.
    pub fault: Option<String>,
    /// Repetitions completed.
    pub reps: Option<i64>,
    /// Session time. Unit: \[s\].
    pub duration_s: Option<f64>,
    /// Largest |force| on the handle. Unit: \[N\].
    pub max_force_n: Option<f64>,
    /// Mean |force| on the handle. Unit: \[N\].
    pub mean_force_n: Option<f64>,
    /// Range of motion of the handle (max − min position). Unit: \[m\].
    pub rom_m: Option<f64>,
}

const SESSION_COLS: &str = "id, patient_id, programme_id, spec_json, log_path, started_unix, \
     ended_unix, status, fault, reps, duration_s, max_force_n, mean_force_n, rom_m";

fn session_from_row(r: &rusqlite::Row<'_>) -> rusqlite::Result<SessionRow> {
    let spec: String = r.get(3)?;
    Ok(SessionRow {
        id: r.get(0)?,
        patient: r.get(1)?,
        programme: r.get(2)?,
        spec: serde_json::from_str(&spec).unwrap_or(serde_json::Value::Null),
        log_path: r.get(4)?,
        started_unix: r.get(5)?,
        ended_unix: r.get(6)?,
        status: r.get(7)?,
        fault: r.get(8)?,
        reps: r.get(9)?,
        duration_s: r.get(10)?,
        max_force_n: r.get(11)?,
        mean_force_n: r.get(12)?,
        rom_m: r.get(13)?,
    })
}

/// Record a session that is starting (status `running`); returns its id. The log path is
/// `log_dir/session-ID.csv`, set once the id is known.
pub fn insert_session(
    c: &Connection,
    patient: &str,
    programme: Option<i64>,
    spec: &serde_json::Value,
    log_dir: &Path,
) -> DbResult<(i64, std::path::PathBuf)> {
    ensure_patient(c, patient)?;
    c.execute(
        "INSERT INTO sessions (patient_id, programme_id, spec_json, log_path, started_unix, status)
         VALUES (?1, ?2, ?3, '', ?4, 'running')",
        params![patient, programme, spec.to_string(), unix_now()],
    )
    .map_err(e)?;
    let id = c.last_insert_rowid();
    let path = log_dir.join(format!("session-{id}.csv"));
    c.execute(
        "UPDATE sessions SET log_path = ?2 WHERE id = ?1",
        params![id, path.to_string_lossy()],
    )
    .map_err(e)?;
    Ok((id, path))
}

/// The outcome of a session, for its row.
#[derive(Debug, Clone, Default)]
pub struct SessionResult {
    /// Final status (see [`SessionRow::status`]).
    pub status: String,
    /// The fault, by name with what to do.
    pub fault: Option<String>,
    /// Repetitions completed.
    pub reps: i64,
    /// Session time. Unit: \[s\].
    pub duration_s: f64,
    /// Largest |force|. Unit: \[N\].
    pub max_force_n: f64,
    /// Mean |force|. Unit: \[N\].
    pub mean_force_n: Option<f64>,
    /// Range of motion. Unit: \[m\].
    pub rom_m: Option<f64>,
}

/// Close a session's row. `ended` is `None` for an interrupted session (its end is not known).
pub fn finish_session(
    c: &Connection,
    id: i64,
    r: &SessionResult,
    ended: Option<i64>,
) -> DbResult<()> {
    c.execute(
        "UPDATE sessions SET status = ?2, fault = ?3, reps = ?4, duration_s = ?5,
             max_force_n = ?6, mean_force_n = ?7, rom_m = ?8, ended_unix = ?9
         WHERE id = ?1",
        params![
            id,
            r.status,
            r.fault,
            r.reps,
            r.duration_s,
            r.max_force_n,
            r.mean_force_n,
            r.rom_m,
            ended
        ],
    )
    .map_err(e)?;
    Ok(())
}

/// One session.
pub fn session(c: &Connection, id: i64) -> DbResult<Option<SessionRow>> {
    c.query_row(
        &format!("SELECT {SESSION_COLS} FROM sessions WHERE id = ?1"),
        params![id],
        session_from_row,
    )
    .optional()
    .map_err(e)
}

/// Sessions, newest first, of one patient if given.
pub fn sessions(c: &Connection, patient: Option<&str>) -> DbResult<Vec<SessionRow>> {
    let mut st = c
        .prepare(&format!(
            "SELECT {SESSION_COLS} FROM sessions WHERE (?1 IS NULL OR patient_id = ?1)
             ORDER BY id DESC"
        ))
        .map_err(e)?;
    let rows = st
        .query_map(params![patient], session_from_row)
        .map_err(e)?;
    rows.collect::<Result<Vec<_>, _>>().map_err(e)
}

/// Sessions still marked `running` (at startup: the server died during them).
pub fn running_sessions(c: &Connection) -> DbResult<Vec<SessionRow>> {
    let mut st = c
        .prepare(&format!(
            "SELECT {SESSION_COLS} FROM sessions WHERE status = 'running' ORDER BY id"
        ))
        .map_err(e)?;
    let rows = st.query_map([], session_from_row).map_err(e)?;
    rows.collect::<Result<Vec<_>, _>>().map_err(e)
}

#[cfg(test)]
mod tests {
    #![allow(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing
    )]
    use super::*;

    #[test]
    fn migrations_run_in_order_and_keep_data() {
        let mut c = Connection::open_in_memory().unwrap();
        // A version-1 database with a session in it.
        c.execute_batch(MIGRATIONS[0]).unwrap();
        c.pragma_update(None, "user_version", 1).unwrap();
        ensure_patient(&c, "P1").unwrap();
        let (id, _) = insert_session(
            &c,
            "P1",
            None,
            &serde_json::json!({"reps": 2}),
            Path::new("/x"),
        )
        .unwrap();
        assert_eq!(migrate(&mut c).unwrap(), schema_version());
        let v: i64 = c
            .pragma_query_value(None, "user_version", |r| r.get(0))
            .unwrap();
        assert_eq!(v, schema_version());
        let s = session(&c, id).unwrap().unwrap();
        assert_eq!(s.status, "running");
        assert_eq!(s.log_path, "/x/session-1.csv");
        // The index of migration 2 exists; migrating again changes nothing.
        let n: i64 = c
            .query_row(
                "SELECT COUNT(*) FROM sqlite_master WHERE name = 'sessions_by_patient'",
                [],
                |r| r.get(0),
            )
            .unwrap();
        assert_eq!(n, 1);
        assert_eq!(migrate(&mut c).unwrap(), schema_version());
    }

    #[test]
    fn a_newer_database_is_refused() {
        let mut c = Connection::open_in_memory().unwrap();
        c.pragma_update(None, "user_version", schema_version() + 1)
            .unwrap();
        let err = migrate(&mut c).unwrap_err();
        assert!(err.contains("newer"), "{err}");
    }

    #[test]
    fn archiving_keeps_the_programme() {
        let mut c = Connection::open_in_memory().unwrap();
        migrate(&mut c).unwrap();
        let id = insert_programme(&c, "P2", "week 1", &serde_json::json!({"reps": 3})).unwrap();
        assert!(archive_programme(&c, id).unwrap());
        assert!(programmes(&c, Some("P2"), false).unwrap().is_empty());
        let all = programmes(&c, Some("P2"), true).unwrap();
        assert_eq!(all.len(), 1);
        assert!(all[0].archived);
        assert!(!archive_programme(&c, 999).unwrap());
    }
}
