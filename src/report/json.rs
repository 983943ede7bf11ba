//! report.json / report.csv.
