//! Global registration: initial placement of a mold against a panel.
