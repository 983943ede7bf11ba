//! Output directory handling: write to a temporary dir, move into place.
