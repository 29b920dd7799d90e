//! Access and CSRF checks, on every request (the WebSocket upgrade included).
//!
//! * **Token** (required when binding anything but loopback; optional otherwise): the request
//!   carries it as `Authorization: Bearer TOKEN`, the `linarm_token` cookie, or `?token=TOKEN`
//!   (how a browser first opens the page; the answer then sets the cookie, `HttpOnly;
//!   SameSite=Strict`, so the page's own requests and its WebSocket carry it). 401 otherwise.
//! * **CSRF**: every request that changes something (any method but GET/HEAD) must be
//!   `Content-Type: application/json` (a cross-site form cannot send that, and a cross-site
//!   `fetch` with it needs a CORS pre-flight this server never grants) and, when the browser
//!   names an `Origin`, it must be this server's own (403 otherwise).
//! * The WebSocket's `Origin` must be present and this server's own (`ws.rs`).

use super::state::Shared;
use axum::extract::{Request, State};
use axum::http::{header, HeaderMap, HeaderValue, Method, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use std::io::Read;
use std::sync::Arc;

/// `n` random bytes from the OS, as hex.
pub fn random_hex(n: usize) -> String {
    let mut buf = vec![0u8; n];
    let ok = std::fs::File::open("/dev/urandom")
        .and_then(|mut f| f.read_exact(&mut buf))
        .is_ok();
    if !ok {
        // No /dev/urandom: the clock and the pid (a client id, never a token: see `new_token`).
        let t = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let seed = t ^ (u128::from(std::process::id()) << 64);
        for (i, b) in buf.iter_mut().enumerate() {
            *b = (seed >> ((i % 16) * 8)) as u8 ^ (i as u8).wrapping_mul(151);
        }
    }
    buf.iter().map(|b| format!("{b:02x}")).collect()
}

/// A new access token: 32 random bytes from the OS, or an error (never a weak token).
pub fn new_token() -> Result<String, String> {
    let mut buf = [0u8; 32];
    std::fs::File::open("/dev/urandom")
        .and_then(|mut f| f.read_exact(&mut buf))
        .map_err(|e| format!("no random source for a token (/dev/urandom: {e})"))?;
    Ok(buf.iter().map(|b| format!("{b:02x}")).collect())
}

fn ct_eq(a: &[u8], b: &[u8]) -> bool {
    if a.len() != b.len() {
        return false;
    }
    a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// Whether the request's `Origin` is this server's own (`http://` + `Host`). Without an
/// `Origin`: `!required`.
pub fn same_origin(headers: &HeaderMap, required: bool) -> bool {
    let Some(origin) = headers.get(header::ORIGIN).and_then(|o| o.to_str().ok()) else {
        return !required;
    };
    let Some(host) = headers.get(header::HOST).and_then(|h| h.to_str().ok()) else {
        return false;
    };
    origin == format!("http://{host}")
}

fn token_of(req: &Request) -> (Option<String>, bool) {
    let h = req.headers();
    if let Some(v) = h
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "))
    {
        return (Some(v.trim().to_owned()), false);
    }
    for c in h.get_all(header::COOKIE) {
        if let Ok(c) = c.to_str() {
            for part in c.split(';') {
                if let Some(v) = part.trim().strip_prefix("linarm_token=") {
                    return (Some(v.to_owned()), false);
                }
            }
        }
    }
    if let Some(q) = req.uri().query() {
        for part in q.split('&') {
            if let Some(v) = part.strip_prefix("token=") {
                return (Some(v.to_owned()), true);
            }
        }
    }
    (None, false)
}

fn refuse(status: StatusCode, msg: &str) -> Response {
    (status, axum::Json(serde_json::json!({ "error": msg }))).into_response()
}

/// The middleware: token, then the CSRF rules.
pub async fn guard(State(sh): State<Arc<Shared>>, req: Request, next: Next) -> Response {
    let mut set_cookie = None;
    if let Some(token) = &sh.token {
        let (given, from_query) = token_of(&req);
        match given {
            Some(g) if ct_eq(g.as_bytes(), token.as_bytes()) => {
                if from_query {
                    set_cookie = HeaderValue::from_str(&format!(
                        "linarm_token={token}; HttpOnly; SameSite=Strict; Path=/"
                    ))
                    .ok();
                }
            }
            Some(_) => return refuse(StatusCode::UNAUTHORIZED, "wrong access token"),
            None => {
                return refuse(
                    StatusCode::UNAUTHORIZED,
                    "this server needs its access token: open the URL it printed (…?token=…) \
                     or send Authorization: Bearer TOKEN",
                )
            }
        }
    }
    let m = req.method();
    if m != Method::GET && m != Method::HEAD {
        let json = req
            .headers()
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .is_some_and(|v| {
                v.split(';')
                    .next()
                    .is_some_and(|t| t.trim().eq_ignore_ascii_case("application/json"))
            });
        if !json {
            return refuse(
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                "requests that change something must be Content-Type: application/json",
            );
        }
        if !same_origin(req.headers(), false) {
            return refuse(
                StatusCode::FORBIDDEN,
                "cross-origin request refused: its Origin is not this server's",
            );
        }
    }
    let mut resp = next.run(req).await;
    if let Some(c) = set_cookie {
        resp.headers_mut().insert(header::SET_COOKIE, c);
    }
    resp
}
