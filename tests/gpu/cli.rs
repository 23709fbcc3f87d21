//! CLI (placeholder replaced below).
