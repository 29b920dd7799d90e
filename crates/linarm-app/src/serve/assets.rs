//! The front end: plain HTML, CSS and JavaScript with `<canvas>`, embedded in the binary (no
//! build step, no network: the app works offline).

use axum::extract::Path;
use axum::http::{header, StatusCode};
use axum::response::{Html, IntoResponse, Response};

const PATIENT: &str = include_str!("../../assets/patient.html");
const THERAPIST: &str = include_str!("../../assets/therapist.html");

/// The embedded files under `/assets/`.
const FILES: &[(&str, &str, &str)] = &[
    (
        "app.css",
        "text/css; charset=utf-8",
        include_str!("../../assets/app.css"),
    ),
    (
        "common.js",
        "text/javascript; charset=utf-8",
        include_str!("../../assets/common.js"),
    ),
    (
        "therapist.js",
        "text/javascript; charset=utf-8",
        include_str!("../../assets/therapist.js"),
    ),
    (
        "patient.js",
        "text/javascript; charset=utf-8",
        include_str!("../../assets/patient.js"),
    ),
];

const CSP: &str = "default-src 'self'; connect-src 'self'; img-src 'self' data:; \
                   style-src 'self'; script-src 'self'; frame-ancestors 'none'";

fn page(body: &'static str) -> Response {
    (
        [
            (header::CONTENT_SECURITY_POLICY, CSP),
            (header::X_FRAME_OPTIONS, "DENY"),
            (header::CACHE_CONTROL, "no-store"),
        ],
        Html(body),
    )
        .into_response()
}

/// `GET /`: the patient's game.
pub async fn patient_page() -> Response {
    page(PATIENT)
}

/// `GET /therapist`.
pub async fn therapist_page() -> Response {
    page(THERAPIST)
}

/// `GET /assets/{name}`.
pub async fn asset(Path(name): Path<String>) -> Response {
    match FILES.iter().find(|(n, _, _)| *n == name) {
        Some((_, ct, body)) => (
            [
                (header::CONTENT_TYPE, *ct),
                (header::CACHE_CONTROL, "no-cache"),
            ],
            *body,
        )
            .into_response(),
        None => not_found().await,
    }
}

/// Anything else.
pub async fn not_found() -> Response {
    (
        StatusCode::NOT_FOUND,
        axum::Json(serde_json::json!({"error": "not found"})),
    )
        .into_response()
}
