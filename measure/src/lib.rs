//! tireeye-measure
