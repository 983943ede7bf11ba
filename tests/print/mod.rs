//! Printing a page to PDF with headless Chromium and reading the PDF back
//! with poppler (`pdfinfo`, `pdftotext`), for the report's print tests.
//! Tests install nothing: a missing tool fails with the command that
//! installs it. Chromium is `$ISOPANEL_CHROMIUM` if set, else `chromium`.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::APT_INSTALL as INSTALL;

fn run(cmd: &mut Command, what: &str) -> std::process::Output {
    match cmd.output() {
        Ok(o) => o,
        Err(e) => panic!("cannot run {what} ({e}); install it with `{INSTALL}`"),
    }
}

/// Print `page` to `dir/<stem>.pdf` the way a QA reviewer would (the page's
/// own @page size, no header or footer) and return the PDF's path.
pub fn print_pdf(page: &Path, dir: &Path) -> PathBuf {
    print_pdf_with(&crate::common::chromium(), page, dir)
}

/// [`print_pdf`] with the browser `bin`.
pub fn print_pdf_with(bin: &Path, page: &Path, dir: &Path) -> PathBuf {
    let stem = page.file_stem().unwrap().to_string_lossy().into_owned();
    let pdf = dir.join(format!("{stem}.pdf"));
    let profile = tempfile::tempdir_in(dir).unwrap();
    let page = std::fs::canonicalize(page).unwrap();
    // `timeout` so a stuck browser fails the test instead of hanging it.
    let out = run(
        Command::new("timeout")
            .arg("180")
            .arg(bin)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
            ])
            .arg(format!("--user-data-dir={}", profile.path().display()))
            .arg("--no-pdf-header-footer")
            .arg(format!("--print-to-pdf={}", pdf.display()))
            .arg(format!("file://{}", page.display())),
        "chromium",
    );
    assert_ne!(
        out.status.code(),
        Some(127),
        "{} not found; install it with `{INSTALL}` (or set ISOPANEL_CHROMIUM)",
        bin.display()
    );
    assert!(
        pdf.exists(),
        "chromium wrote no PDF (status {:?}): {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    pdf
}

/// `(pages, width_pt, height_pt)` of a PDF (first page's size).
pub fn pdf_info(pdf: &Path) -> (usize, f64, f64) {
    let out = run(Command::new("pdfinfo").arg(pdf), "pdfinfo");
    assert!(out.status.success(), "pdfinfo failed on {}", pdf.display());
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let field = |name: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(name))
            .unwrap_or_else(|| panic!("no `{name}` in pdfinfo output:\n{text}"))
            .trim()
            .to_string()
    };
    let pages: usize = field("Pages:").parse().unwrap();
    let size = field("Page size:");
    let nums: Vec<f64> = size
        .split_whitespace()
        .filter_map(|w| w.parse().ok())
        .collect();
    (pages, nums[0], nums[1])
}

/// The printed text of [`pdf_lines`] as one string, every run of
/// whitespace one space (for finding a row that wraps).
pub fn text_of(lines: &[String]) -> String {
    let words: Vec<&str> = lines
        .iter()
        .filter(|l| !l.is_empty())
        .map(String::as_str)
        .collect();
    words.join(" ")
}

/// The PDF's text lines in printed layout, whitespace runs one space.
pub fn pdf_lines(pdf: &Path) -> Vec<String> {
    let out = run(
        Command::new(crate::common::pdftotext())
            .arg("-layout")
            .arg(pdf)
            .arg("-"),
        "pdftotext",
    );
    assert!(
        out.status.success(),
        "pdftotext failed on {}",
        pdf.display()
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| l.split_whitespace().collect::<Vec<_>>().join(" "))
        .collect()
}

/// The table row of the panel whose cut file is `dxf` as printed: its line
/// and the continuation lines of a wrapped cell (those before the next
/// line holding another cut file, at most 3).
pub fn printed_row(lines: &[String], dxf: &str) -> String {
    let at = lines
        .iter()
        .position(|l| l.contains(dxf))
        .unwrap_or_else(|| panic!("{dxf} not printed"));
    let mut row = lines[at].clone();
    for l in lines.iter().skip(at + 1).take(3) {
        if l.contains(".dxf") || l.is_empty() {
            break;
        }
        row.push(' ');
        row.push_str(l);
    }
    row
}

/// Print the report `page` (beside its `report`, the parsed report.json) to
/// PDF in `dir` and check what a QA reviewer needs of the paper: A3
/// landscape, the whole header row, and every panel's row from its id to the
/// last column (its cut file) with its verdict and each failed check.
/// Returns the page count.
pub fn assert_prints_every_row(page: &Path, dir: &Path, report: &serde_json::Value) -> usize {
    let pdf = print_pdf(page, dir);
    if let Some(keep) = std::env::var_os("ISOPANEL_KEEP_PDF") {
        std::fs::copy(&pdf, keep).unwrap();
    }
    let (pages, w, h) = pdf_info(&pdf);
    eprintln!(
        "{} printed on {pages} pages of {w} × {h} pt",
        page.display()
    );
    assert!(
        (w - 1190.55).abs() < 1.0 && (h - 841.89).abs() < 1.0,
        "{w} × {h} pt"
    );
    let lines = pdf_lines(&pdf);
    let text = text_of(&lines);
    let header = column_headers("m").join(" ");
    assert!(text.contains(&header), "header row `{header}` not printed");
    for p in report["panels"].as_array().unwrap() {
        let row = printed_row(&lines, p["dxf"].as_str().unwrap());
        let id = p["id"].as_str().unwrap();
        assert!(
            row.starts_with(id),
            "`{row}`: the row does not start with {id}"
        );
        let verdict = if p["pass"] == true { "pass" } else { "FAIL" };
        assert!(row.contains(verdict), "`{row}`: {verdict} not printed");
        for c in p["failures"].as_array().unwrap() {
            let c = c.as_str().unwrap();
            assert!(row.contains(c), "`{row}`: failed check {c} not printed");
        }
    }
    pages
}

/// Render `pdf`'s page `page` (1-based) to a PNG at `dpi`; returns its path.
pub fn pdf_page_png(pdf: &Path, page: usize, dpi: u32, dir: &Path) -> PathBuf {
    let prefix = dir.join(format!("page{page}"));
    let out = run(
        Command::new("pdftoppm")
            .arg("-png")
            .arg("-r")
            .arg(dpi.to_string())
            .arg("-f")
            .arg(page.to_string())
            .arg("-l")
            .arg(page.to_string())
            .arg("-singlefile")
            .arg(pdf)
            .arg(&prefix),
        "pdftoppm",
    );
    assert!(out.status.success(), "pdftoppm failed");
    prefix.with_extension("png")
}

/// The panel table's column headers as the page prints them (`model` the
/// model unit of the K column).
pub fn column_headers(model: &str) -> Vec<String> {
    [
        "id",
        "mold",
        "kind",
        &format!("K mean 1/{model}²"),
        "δ_panel max mm",
        "δ_panel avg mm",
        "δ_mold max mm",
        "δ_mold avg mm",
        "δ_panel max rel",
        "δ_panel avg rel",
        "δ_mold max rel",
        "δ_mold avg rel",
        "L-err",
        "diag err",
        "kink °",
        "jet kink °",
        "gap mm",
        "iterations",
        "converged",
        "pass",
        "failed checks",
        "cut file",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}
