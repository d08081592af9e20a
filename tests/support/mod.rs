//! What several end-to-end tests share: a report.html measured in headless
//! Chromium (an independent renderer of MathML, tables and SVG).
#![allow(dead_code)]

pub mod chromium;
