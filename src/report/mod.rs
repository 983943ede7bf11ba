//! The per-panel tolerance report (JSON, CSV, HTML) for QA sign-off.

pub mod html;
pub mod json;
pub mod seams;
