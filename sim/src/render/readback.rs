//! The readback ring: [`READBACK_SLOTS`] mappable buffers, each holding one
//! frame's output colour, mask and distance copied from the output targets
//! (rows padded to `COPY_BYTES_PER_ROW_ALIGNMENT`, sections 256-byte
//! aligned). A frame's slot is mapped asynchronously right after its
//! submission; [`ReadbackRing::read_oldest`] waits for the oldest slot
//! (FIFO), unpads its rows into a [`RenderedFrame`] and frees the slot, so
//! the caller's CPU work on one frame overlaps the GPU work on the next.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

use super::context::GpuContext;
use super::targets::OutputTargets;
use super::types::{READBACK_SLOTS, RenderError, RenderOptions, RenderedFrame};

/// A readback buffer and the frame whose results it will hold.
struct Slot {
    buffer: wgpu::Buffer,
    submission: Option<wgpu::SubmissionIndex>,
    mapped: Arc<Mutex<Option<Result<(), String>>>>,
}

/// Byte layout of a slot's readback buffer.
#[derive(Debug, Clone, Copy)]
struct ReadbackLayout {
    colour_row: u32,
    mask_offset: u64,
    mask_row: u32,
    depth_offset: u64,
    depth_row: u32,
    total: u64,
}

/// `bytes` rounded up to the row alignment of texture-to-buffer copies.
fn padded_row(bytes: u32) -> u32 {
    let a = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    bytes.div_ceil(a) * a
}

impl ReadbackLayout {
    fn new(o: &RenderOptions) -> Self {
        let align = |v: u64| v.div_ceil(256) * 256;
        let h = u64::from(o.height);
        let colour_row = padded_row(o.width * 4);
        let mask_row = padded_row(o.width);
        let depth_row = padded_row(o.width * 4);
        let mask_offset = align(u64::from(colour_row) * h);
        let mask_size = if o.write_mask {
            u64::from(mask_row) * h
        } else {
            0
        };
        let depth_offset = align(mask_offset + mask_size);
        let depth_size = if o.write_depth {
            u64::from(depth_row) * h
        } else {
            0
        };
        Self {
            colour_row,
            mask_offset,
            mask_row,
            depth_offset,
            depth_row,
            total: depth_offset + depth_size,
        }
    }
}

/// See the module doc.
pub(super) struct ReadbackRing {
    layout: ReadbackLayout,
    slots: Vec<Slot>,
    /// Slots of the submitted frames, oldest first.
    in_flight: VecDeque<usize>,
}

impl ReadbackRing {
    pub(super) fn new(device: &wgpu::Device, opts: &RenderOptions) -> Self {
        let layout = ReadbackLayout::new(opts);
        let slots = (0..READBACK_SLOTS)
            .map(|i| Slot {
                buffer: device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(&format!("readback {i}")),
                    size: layout.total,
                    usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                    mapped_at_creation: false,
                }),
                submission: None,
                mapped: Arc::new(Mutex::new(None)),
            })
            .collect();
        Self {
            layout,
            slots,
            in_flight: VecDeque::new(),
        }
    }

    /// Frames submitted and not yet read back.
    pub(super) fn in_flight(&self) -> usize {
        self.in_flight.len()
    }

    /// Every slot holds a frame in flight.
    pub(super) fn is_full(&self) -> bool {
        self.in_flight.len() >= self.slots.len()
    }

    /// A slot no frame in flight uses.
    pub(super) fn free_slot(&self) -> Result<usize, RenderError> {
        (0..self.slots.len())
            .find(|i| !self.in_flight.contains(i))
            .ok_or_else(|| RenderError::Gpu("no free readback slot".into()))
    }

    /// Records the copies of the output targets into slot `slot_index`.
    pub(super) fn encode_copies(
        &self,
        enc: &mut wgpu::CommandEncoder,
        slot_index: usize,
        outputs: &OutputTargets,
        opts: &RenderOptions,
    ) {
        let slot = &self.slots[slot_index];
        let rb = self.layout;
        let extent = wgpu::Extent3d {
            width: opts.width,
            height: opts.height,
            depth_or_array_layers: 1,
        };
        let copy = |enc: &mut wgpu::CommandEncoder, tex: &wgpu::Texture, offset: u64, row: u32| {
            enc.copy_texture_to_buffer(
                tex.as_image_copy(),
                wgpu::TexelCopyBufferInfo {
                    buffer: &slot.buffer,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset,
                        bytes_per_row: Some(row),
                        rows_per_image: None,
                    },
                },
                extent,
            );
        };
        copy(enc, &outputs.colour, 0, rb.colour_row);
        if let Some(t) = &outputs.mask {
            copy(enc, t, rb.mask_offset, rb.mask_row);
        }
        if let Some(t) = &outputs.depth {
            copy(enc, t, rb.depth_offset, rb.depth_row);
        }
    }

    /// Maps slot `slot_index` once `submission` (which holds its copies)
    /// completes, and queues it as the newest frame in flight.
    pub(super) fn map(&mut self, slot_index: usize, submission: wgpu::SubmissionIndex) {
        let slot = &mut self.slots[slot_index];
        let flag = Arc::clone(&slot.mapped);
        if let Ok(mut f) = flag.lock() {
            *f = None;
        }
        slot.buffer.map_async(wgpu::MapMode::Read, .., move |r| {
            if let Ok(mut f) = flag.lock() {
                *f = Some(r.map_err(|e| e.to_string()));
            }
        });
        slot.submission = Some(submission);
        self.in_flight.push_back(slot_index);
    }

    /// Waits for the oldest frame in flight and returns it.
    pub(super) fn read_oldest(
        &mut self,
        ctx: &GpuContext,
        opts: &RenderOptions,
    ) -> Result<RenderedFrame, RenderError> {
        let slot_index = self
            .in_flight
            .pop_front()
            .ok_or(RenderError::NothingInFlight)?;
        let slot = &mut self.slots[slot_index];
        let submission = slot.submission.take();
        let take_state = |slot: &Slot| -> Result<Option<Result<(), String>>, RenderError> {
            Ok(slot
                .mapped
                .lock()
                .map_err(|_| RenderError::Gpu("map flag poisoned".into()))?
                .take())
        };
        let wait = |submission_index| {
            ctx.device
                .poll(wgpu::PollType::Wait {
                    submission_index,
                    timeout: None,
                })
                .map_err(|e| RenderError::Gpu(e.to_string()))
        };
        wait(submission)?;
        let mut state = take_state(slot)?;
        if state.is_none() {
            // The map callback can still be pending once the submission is
            // done (seen on lavapipe under load): wait for all work, which
            // runs the pending callbacks, and look again.
            wait(None)?;
            state = take_state(slot)?;
        }
        match state {
            Some(Ok(())) => {}
            Some(Err(e)) => return Err(RenderError::Gpu(format!("readback mapping failed: {e}"))),
            None => {
                return Err(RenderError::Gpu(
                    "readback buffer not mapped after the GPU finished".into(),
                ));
            }
        }
        let (w, h) = (opts.width as usize, opts.height as usize);
        let rb = self.layout;
        let frame = {
            let view = slot
                .buffer
                .get_mapped_range(..)
                .map_err(|e| RenderError::Gpu(e.to_string()))?;
            let data: &[u8] = &view;
            let mut rgb = Vec::with_capacity(w * h * 3);
            for row in data[..rb.colour_row as usize * h].chunks_exact(rb.colour_row as usize) {
                for px in row[..w * 4].chunks_exact(4) {
                    rgb.extend_from_slice(&px[..3]);
                }
            }
            let mask = opts.write_mask.then(|| {
                let start = rb.mask_offset as usize;
                let mut m = Vec::with_capacity(w * h);
                for row in
                    data[start..start + rb.mask_row as usize * h].chunks_exact(rb.mask_row as usize)
                {
                    m.extend_from_slice(&row[..w]);
                }
                m
            });
            let depth = opts.write_depth.then(|| {
                let start = rb.depth_offset as usize;
                let mut d = Vec::with_capacity(w * h);
                for row in data[start..start + rb.depth_row as usize * h]
                    .chunks_exact(rb.depth_row as usize)
                {
                    d.extend(
                        row[..w * 4]
                            .chunks_exact(4)
                            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                    );
                }
                d
            });
            RenderedFrame {
                width: opts.width,
                height: opts.height,
                rgb,
                mask,
                depth,
            }
        };
        slot.buffer.unmap();
        ctx.take_error()?;
        Ok(frame)
    }
}
