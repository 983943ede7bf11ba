//! Seam metrics: kink angle, gap.
