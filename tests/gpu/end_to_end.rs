//! End to end on the GPU backend (placeholder replaced below).
