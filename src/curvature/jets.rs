//! Osculating jets (Cazals & Pouget 2003).
