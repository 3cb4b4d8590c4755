//! What `tireeye render` and `tireeye export-mesh` write: the labelled
//! dataset ([`dataset`]: frames, `frames.jsonl`, `truth.json`,
//! `calibration.json`, `manifest.json`, resumable and shardable: [`shard`])
//! and tire
//! meshes as OBJ or glb ([`export`]). Every file goes through
//! `tireeye_fsio`'s atomic, durable write.

pub mod dataset;
pub mod export;
pub mod shard;
