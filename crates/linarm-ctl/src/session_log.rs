//! Session log: every tick appended to a text file, written by a logger thread outside the
//! time-critical part of the loop, flushed and fsynced at intervals and at once on a fault.
//!
//! # Format (version 1)
//! ```text
//! # linarm session log v1
//! # key: value                      ← metadata, one per line (date, device, limits, tuning…)
//! t_s,x1_m,x2_m,xm_m,…              ← the column header (LogRecord::COLUMNS)
//! 0.001,0.2,0.3,0.25,…              ← one line per tick
//! # fault t_s=0.512 name=force_limit detail=handle force 61 N beyond ±50 N
//! # end ticks=512 dropped=0
//! ```
//! A crash leaves every line up to the last flush; a torn last line is ignored by [`read_log`].
//! Records are `Copy` and pass through a bounded channel: the loop never blocks on the disk; if the
//! channel were ever full the record is counted as dropped (reported in the end line and
//! [`LogStats`]). A fault blocks until the logger has written and fsynced everything before it.

use crate::error::{LinarmError, Result};
use crate::fault::Fault;
use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::thread::JoinHandle;

/// First line of every log.
pub const LOG_MAGIC: &str = "# linarm session log v1";

/// One tick of a session, all SI.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LogRecord {
    /// Session time (device clock, from the first state). Unit: \[s\].
    pub t: f64,
    /// Measured carriage 1 position. Unit: \[m\].
    pub x1: f64,
    /// Measured carriage 2 position. Unit: \[m\].
    pub x2: f64,
    /// Measured handle position. Unit: \[m\].
    pub x_m: f64,
    /// Commanded carriage 1 target. Unit: \[m\].
    pub target1: f64,
    /// Commanded carriage 2 target. Unit: \[m\].
    pub target2: f64,
    /// Motors enabled by the command.
    pub enable: bool,
    /// Estimated handle force f_m. Unit: \[N\].
    pub force: f64,
    /// Filtered handle velocity. Unit: \[m/s\].
    pub velocity: f64,
    /// Rendered stiffness request k_d (after clamping). Unit: \[N/m\].
    pub k_d: f64,
    /// Mechanical stiffness target k_q. Unit: \[N/m\].
    pub k_q: f64,
    /// Virtual series stiffness k_c. Unit: \[N/m\].
    pub k_c: f64,
    /// Exercise reference position. Unit: \[m\].
    pub x_ref: f64,
    /// Mode code (`Mode::code`).
    pub mode: u8,
    /// Repetition number (1-based, 0 = none).
    pub rep: u32,
    /// Fault code (`Fault::code`, 0 = none), latched faults included.
    pub fault: u8,
    /// Flags: bit 0 stiffness clamped, 1 reach clamped, 2 position clamped, 3 rate limited, 4 no new state.
    pub flags: u8,
    /// Switch bits (bit i = switch i).
    pub switches: u8,
}

impl LogRecord {
    /// Column names, in order.
    pub const COLUMNS: [&'static str; 18] = [
        "t_s",
        "x1_m",
        "x2_m",
        "xm_m",
        "target1_m",
        "target2_m",
        "enable",
        "force_n",
        "velocity_mps",
        "kd_npm",
        "kq_npm",
        "kc_npm",
        "xref_m",
        "mode",
        "rep",
        "fault",
        "flags",
        "switches",
    ];

    fn write_csv(&self, s: &mut String) {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            self.t,
            self.x1,
            self.x2,
            self.x_m,
            self.target1,
            self.target2,
            u8::from(self.enable),
            self.force,
            self.velocity,
            self.k_d,
            self.k_q,
            self.k_c,
            self.x_ref,
            self.mode,
            self.rep,
            self.fault,
            self.flags,
            self.switches
        );
    }

    fn parse(line: &str, n: usize) -> Result<Self> {
        let bad = |what: &str| LinarmError::LogParse {
            line: n,
            reason: what.to_owned(),
        };
        let mut it = line.split(',');
        let mut f = || -> Result<f64> {
            it.next()
                .ok_or_else(|| bad("missing column"))?
                .trim()
                .parse::<f64>()
                .map_err(|e| bad(&e.to_string()))
        };
        let t = f()?;
        let x1 = f()?;
        let x2 = f()?;
        let x_m = f()?;
        let target1 = f()?;
        let target2 = f()?;
        let enable = f()? != 0.0;
        let force = f()?;
        let velocity = f()?;
        let k_d = f()?;
        let k_q = f()?;
        let k_c = f()?;
        let x_ref = f()?;
        let int = |v: f64, max: f64| -> Result<f64> {
            if v.fract() == 0.0 && (0.0..=max).contains(&v) {
                Ok(v)
            } else {
                Err(bad("integer column out of range"))
            }
        };
        let mode = int(f()?, 255.0)? as u8;
        let rep = int(f()?, f64::from(u32::MAX))? as u32;
        let fault = int(f()?, 255.0)? as u8;
        let flags = int(f()?, 255.0)? as u8;
        let switches = int(f()?, 255.0)? as u8;
        Ok(Self {
            t,
            x1,
            x2,
            x_m,
            target1,
            target2,
            enable,
            force,
            velocity,
            k_d,
            k_q,
            k_c,
            x_ref,
            mode,
            rep,
            fault,
            flags,
            switches,
        })
    }
}

/// When the logger flushes and fsyncs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LogOptions {
    /// Flush the buffer to the OS every this many records.
    pub flush_every: u32,
    /// fsync every this many records.
    pub sync_every: u32,
    /// Capacity of the channel between the loop and the logger. Unit: \[record\].
    pub capacity: usize,
}

impl Default for LogOptions {
    /// At 1 kHz: flush every 50 ms, fsync every second, 16 s of buffering.
    fn default() -> Self {
        Self {
            flush_every: 50,
            sync_every: 1000,
            capacity: 16_384,
        }
    }
}

/// What the logger wrote.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LogStats {
    /// Records written.
    pub records: u64,
    /// Records dropped because the channel was full.
    pub dropped: u64,
    /// fsyncs done.
    pub syncs: u64,
    /// Fault lines written.
    pub faults: u64,
}

enum Msg {
    Record(LogRecord),
    Fault {
        t: f64,
        fault: Fault,
        done: SyncSender<()>,
    },
    Note(String),
    Sync(SyncSender<()>),
    End {
        dropped: u64,
    },
}

/// The writing end of a session log.
pub struct SessionLog {
    path: PathBuf,
    tx: Option<SyncSender<Msg>>,
    worker: Option<JoinHandle<Result<LogStats>>>,
    dropped: u64,
}

impl std::fmt::Debug for SessionLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SessionLog")
            .field("path", &self.path)
            .field("dropped", &self.dropped)
            .finish()
    }
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> LinarmError {
    LinarmError::Log {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

impl SessionLog {
    /// Create (truncate) `path`, write the header with `meta` (key, value) pairs, fsync it, and
    /// start the logger thread.
    pub fn create(
        path: impl AsRef<Path>,
        meta: &[(&str, String)],
        opts: LogOptions,
    ) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let file = File::create(&path).map_err(|e| io_err(&path, e))?;
        let mut w = BufWriter::new(file);
        let mut head = String::new();
        let _ = writeln!(head, "{LOG_MAGIC}");
        for (k, v) in meta {
            let k = k.replace([':', '\n'], "_");
            let v = v.replace('\n', " ");
            let _ = writeln!(head, "# {k}: {v}");
        }
        let _ = writeln!(head, "{}", LogRecord::COLUMNS.join(","));
        w.write_all(head.as_bytes()).map_err(|e| io_err(&path, e))?;
        w.flush().map_err(|e| io_err(&path, e))?;
        w.get_ref().sync_all().map_err(|e| io_err(&path, e))?;
        let (tx, rx) = mpsc::sync_channel(opts.capacity.max(1));
        let wpath = path.clone();
        let worker = std::thread::Builder::new()
            .name("linarm-log".into())
            .spawn(move || writer_thread(w, rx, opts, wpath))
            .map_err(|e| io_err(&path, e))?;
        Ok(Self {
            path,
            tx: Some(tx),
            worker: Some(worker),
            dropped: 0,
        })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }
    /// Records dropped so far (channel full).
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Queue one tick record; never blocks. Returns `false` if it was dropped.
    pub fn record(&mut self, r: &LogRecord) -> bool {
        let ok = match &self.tx {
            Some(tx) => match tx.try_send(Msg::Record(*r)) {
                Ok(()) => true,
                Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => false,
            },
            None => false,
        };
        if !ok {
            self.dropped += 1;
        }
        ok
    }

    /// Write a fault line after every record queued so far, flush and fsync; blocks until done.
    pub fn fault(&mut self, t: f64, fault: Fault) {
        if let Some(tx) = &self.tx {
            let (dtx, drx) = mpsc::sync_channel(1);
            if tx
                .send(Msg::Fault {
                    t,
                    fault,
                    done: dtx,
                })
                .is_ok()
            {
                let _ = drx.recv();
            }
        }
    }

    /// Write a free-text note line (`# note …`), e.g. re-enable events. May block if the channel is full.
    pub fn note(&mut self, text: impl Into<String>) {
        if let Some(tx) = &self.tx {
            let _ = tx.send(Msg::Note(text.into()));
        }
    }

    /// Flush and fsync everything queued so far; blocks until done.
    pub fn sync(&mut self) {
        if let Some(tx) = &self.tx {
            let (dtx, drx) = mpsc::sync_channel(1);
            if tx.send(Msg::Sync(dtx)).is_ok() {
                let _ = drx.recv();
            }
        }
    }

    /// Write the end line, fsync, stop the thread.
    pub fn finish(mut self) -> Result<LogStats> {
        self.stop()
    }

    fn stop(&mut self) -> Result<LogStats> {
        if let Some(tx) = self.tx.take() {
            let _ = tx.send(Msg::End {
                dropped: self.dropped,
            });
        }
        match self.worker.take() {
            Some(h) => match h.join() {
                Ok(r) => r.map(|s| LogStats {
                    dropped: self.dropped,
                    ..s
                }),
                Err(_) => Err(io_err(&self.path, "logger thread panicked")),
            },
            None => Ok(LogStats {
                dropped: self.dropped,
                ..LogStats::default()
            }),
        }
    }
}

impl Drop for SessionLog {
    fn drop(&mut self) {
        let _ = self.stop();
    }
}

fn writer_thread(
    mut w: BufWriter<File>,
    rx: Receiver<Msg>,
    opts: LogOptions,
    path: PathBuf,
) -> Result<LogStats> {
    let mut stats = LogStats::default();
    let mut line = String::with_capacity(256);
    let mut since_flush = 0u32;
    let mut since_sync = 0u32;
    let sync = |w: &mut BufWriter<File>, stats: &mut LogStats| -> Result<()> {
        w.flush().map_err(|e| io_err(&path, e))?;
        w.get_ref().sync_data().map_err(|e| io_err(&path, e))?;
        stats.syncs += 1;
        Ok(())
    };
    let mut dropped_at_end = 0;
    while let Ok(msg) = rx.recv() {
        match msg {
            Msg::Record(r) => {
                line.clear();
                r.write_csv(&mut line);
                w.write_all(line.as_bytes()).map_err(|e| io_err(&path, e))?;
                stats.records += 1;
                since_flush += 1;
                since_sync += 1;
                if since_sync >= opts.sync_every.max(1) {
                    sync(&mut w, &mut stats)?;
                    since_sync = 0;
                    since_flush = 0;
                } else if since_flush >= opts.flush_every.max(1) {
                    w.flush().map_err(|e| io_err(&path, e))?;
                    since_flush = 0;
                }
            }
            Msg::Fault { t, fault, done } => {
                let _ = writeln!(w, "# fault t_s={t} name={} detail={fault}", fault.name());
                stats.faults += 1;
                sync(&mut w, &mut stats)?;
                since_sync = 0;
                since_flush = 0;
                let _ = done.send(());
            }
            Msg::Note(text) => {
                let _ = writeln!(w, "# note {}", text.replace('\n', " "));
            }
            Msg::Sync(done) => {
                sync(&mut w, &mut stats)?;
                since_sync = 0;
                since_flush = 0;
                let _ = done.send(());
            }
            Msg::End { dropped } => {
                dropped_at_end = dropped;
                break;
            }
        }
    }
    let _ = writeln!(
        w,
        "# end records={} dropped={dropped_at_end}",
        stats.records
    );
    sync(&mut w, &mut stats)?;
    Ok(stats)
}

/// A fault line of a log.
#[derive(Clone, Debug, PartialEq)]
pub struct LoggedFault {
    /// Session time. Unit: \[s\].
    pub t: f64,
    /// `Fault::name`.
    pub name: String,
    /// Human-readable detail.
    pub detail: String,
    /// Index of the first record after the fault line.
    pub after_record: usize,
}

/// A log read back.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LogData {
    /// Metadata (key, value) pairs, in order.
    pub meta: Vec<(String, String)>,
    /// Every complete record.
    pub records: Vec<LogRecord>,
    /// Fault lines.
    pub faults: Vec<LoggedFault>,
    /// Notes.
    pub notes: Vec<String>,
    /// The end line was present (clean finish).
    pub complete: bool,
    /// A torn last line was ignored (crash while writing).
    pub torn_tail: bool,
}

impl LogData {
    /// Metadata value for `key`.
    pub fn meta(&self, key: &str) -> Option<&str> {
        self.meta
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

/// Read a log, tolerating a crash: everything up to the last complete line is returned.
pub fn read_log(path: impl AsRef<Path>) -> Result<LogData> {
    let path = path.as_ref();
    let file = File::open(path).map_err(|e| io_err(path, e))?;
    let mut reader = BufReader::new(file);
    let mut data = LogData::default();
    let mut buf = String::new();
    let mut n = 0usize;
    let mut header_seen = false;
    loop {
        buf.clear();
        let read = reader.read_line(&mut buf).map_err(|e| io_err(path, e))?;
        if read == 0 {
            break;
        }
        n += 1;
        if !buf.ends_with('\n') {
            data.torn_tail = true;
            break;
        }
        let line = buf.trim_end();
        if n == 1 {
            if line != LOG_MAGIC {
                return Err(LinarmError::LogParse {
                    line: 1,
                    reason: format!("not a v1 session log: {line:?}"),
                });
            }
            continue;
        }
        if let Some(rest) = line.strip_prefix("# ") {
            if !header_seen {
                if let Some((k, v)) = rest.split_once(": ") {
                    data.meta.push((k.to_owned(), v.to_owned()));
                }
            } else if let Some(f) = rest.strip_prefix("fault ") {
                let t = f
                    .strip_prefix("t_s=")
                    .and_then(|s| s.split(' ').next())
                    .and_then(|s| s.parse().ok())
                    .unwrap_or(f64::NAN);
                let name = f
                    .split(" name=")
                    .nth(1)
                    .and_then(|s| s.split(' ').next())
                    .unwrap_or("")
                    .to_owned();
                let detail = f.split(" detail=").nth(1).unwrap_or("").to_owned();
                data.faults.push(LoggedFault {
                    t,
                    name,
                    detail,
                    after_record: data.records.len(),
                });
            } else if let Some(note) = rest.strip_prefix("note ") {
                data.notes.push(note.to_owned());
            } else if rest.starts_with("end ") {
                data.complete = true;
            }
            continue;
        }
        if !header_seen {
            if line != LogRecord::COLUMNS.join(",") {
                return Err(LinarmError::LogParse {
                    line: n,
                    reason: "unexpected column header".into(),
                });
            }
            header_seen = true;
            continue;
        }
        data.records.push(LogRecord::parse(line, n)?);
    }
    Ok(data)
}

#[cfg(test)]
#[allow(clippy::indexing_slicing)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("linarm-log-{}-{name}.csv", std::process::id()))
    }

    #[test]
    fn round_trip_with_meta_fault_and_end() {
        let p = tmp("rt");
        let mut log =
            SessionLog::create(&p, &[("mode", "assistive".into())], LogOptions::default()).unwrap();
        for i in 0..10 {
            let r = LogRecord {
                t: i as f64 * 1e-3,
                x_m: 0.4 + 1e-3 * i as f64,
                rep: 1,
                ..Default::default()
            };
            assert!(log.record(&r));
        }
        log.fault(0.01, Fault::EStop);
        let stats = log.finish().unwrap();
        assert_eq!(stats.records, 10);
        let d = read_log(&p).unwrap();
        assert_eq!(d.meta("mode"), Some("assistive"));
        assert_eq!(d.records.len(), 10);
        assert_eq!(d.records[9].x_m, 0.4 + 9e-3);
        assert_eq!(d.faults.len(), 1);
        assert_eq!(d.faults[0].name, "estop");
        assert_eq!(d.faults[0].after_record, 10);
        assert!(d.complete && !d.torn_tail);
        let _ = std::fs::remove_file(&p);
    }

    #[test]
    fn torn_tail_after_a_crash_is_ignored() {
        let p = tmp("torn");
        let mut log = SessionLog::create(&p, &[], LogOptions::default()).unwrap();
        log.record(&LogRecord {
            t: 1.0,
            ..Default::default()
        });
        log.sync();
        // Simulate the crash: leak the logger (no end line) and append half a line.
        std::mem::forget(log);
        let mut f = std::fs::OpenOptions::new().append(true).open(&p).unwrap();
        f.write_all(b"2.0,0.1,0.2").unwrap();
        let d = read_log(&p).unwrap();
        assert_eq!(d.records.len(), 1);
        assert!(d.torn_tail);
        assert!(!d.complete);
        let _ = std::fs::remove_file(&p);
    }
}
