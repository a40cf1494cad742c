//! Mitsunaga & Nayar polynomial response recovery (work in progress).
