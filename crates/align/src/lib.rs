//! Alignment and deghosting of exposure stacks (work in progress).
