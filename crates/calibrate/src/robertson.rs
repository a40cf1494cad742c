//! Robertson, Borman & Stevenson response recovery (work in progress).
