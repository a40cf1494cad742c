//! Evaluation of results (work in progress).
