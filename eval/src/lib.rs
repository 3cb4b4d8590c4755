//! tireeye-eval
