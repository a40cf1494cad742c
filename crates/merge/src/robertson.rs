//! Robertson merge (work in progress).
