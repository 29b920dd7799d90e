//! `GET /ws`: telemetry (~50 Hz during a session), the handle's position while idle (~25 Hz),
//! events and a status message every 500 ms. The upgrade is refused (403) unless its `Origin` is
//! this server's own. Each connection has a client id (`?client=ID` to keep one across
//! reconnects, else a new one, sent in the `hello`); a session started with that id is stopped
//! when its page has had no WebSocket for the grace period.

use super::api::status_json;
use super::auth::same_origin;
use super::state::Shared;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Query, State};
use axum::http::{HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::broadcast::error::RecvError;

/// `?client=ID`.
#[derive(Deserialize, Debug, Default)]
pub struct WsQuery {
    /// The page's client id (kept across reconnects).
    pub client: Option<String>,
}

fn new_client_id() -> String {
    super::auth::random_hex(8)
}

/// The upgrade.
pub async fn upgrade(
    State(sh): State<Arc<Shared>>,
    Query(q): Query<WsQuery>,
    headers: HeaderMap,
    ws: WebSocketUpgrade,
) -> Response {
    if !same_origin(&headers, true) {
        return (
            StatusCode::FORBIDDEN,
            axum::Json(serde_json::json!({
                "error": "WebSocket refused: its Origin is not this server's"
            })),
        )
            .into_response();
    }
    let client = q
        .client
        .filter(|c| !c.is_empty() && c.len() <= 64 && c.bytes().all(|b| b.is_ascii_alphanumeric()))
        .unwrap_or_else(new_client_id);
    ws.on_upgrade(move |socket| serve_socket(sh, socket, client))
}

async fn serve_socket(sh: Arc<Shared>, mut socket: WebSocket, client: String) {
    let mut rx = sh.events.subscribe();
    {
        let mut g = match sh.clients.lock() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        };
        *g.entry(client.clone()).or_insert(0) += 1;
    }
    let hello = serde_json::json!({
        "type": "hello",
        "client": client,
        "status": status_json(&sh),
    });
    let mut ok = socket
        .send(Message::Text(hello.to_string().into()))
        .await
        .is_ok();
    let mut tick = tokio::time::interval(Duration::from_millis(500));
    while ok {
        tokio::select! {
            ev = rx.recv() => match ev {
                Ok(text) => ok = socket.send(Message::Text(text.as_ref().into())).await.is_ok(),
                Err(RecvError::Lagged(_)) => {} // a slow reader loses frames
                Err(RecvError::Closed) => ok = false,
            },
            _ = tick.tick() => {
                let st = serde_json::json!({"type": "status", "status": status_json(&sh)});
                ok = socket.send(Message::Text(st.to_string().into())).await.is_ok();
            }
            msg = socket.recv() => match msg {
                Some(Ok(Message::Close(_))) | None | Some(Err(_)) => ok = false,
                Some(Ok(_)) => {}
            },
        }
    }
    let left = {
        let mut g = match sh.clients.lock() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        };
        let n = g.get(&client).copied().unwrap_or(1).saturating_sub(1);
        if n == 0 {
            g.remove(&client);
        } else {
            g.insert(client.clone(), n);
        }
        n
    };
    if left == 0 {
        watch_lost_page(sh, client);
    }
}

/// The page `client` has no WebSocket any more: if it started the running session, stop that
/// session unless the page is back within the grace period.
fn watch_lost_page(sh: Arc<Shared>, client: String) {
    let Some(run) = sh.running() else { return };
    if run.client.as_deref() != Some(client.as_str()) {
        return;
    }
    tokio::spawn(async move {
        tokio::time::sleep(sh.grace).await;
        let back = match sh.clients.lock() {
            Ok(g) => g.contains_key(&client),
            Err(p) => p.into_inner().contains_key(&client),
        };
        if back {
            return;
        }
        if let Some(now) = sh.running() {
            if now.id == run.id {
                now.stop.store(true, Ordering::SeqCst);
                sh.event(&format!(
                    "{{\"type\":\"stop_requested\",\"session\":{},\"why\":\"the page that started it lost its connection\"}}",
                    run.id
                ));
            }
        }
    });
}
