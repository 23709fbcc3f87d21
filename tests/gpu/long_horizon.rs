//! Long horizon (placeholder replaced below).
