//! A path's data in as few buffers as the device's largest allocation
//! (`maxMemoryAllocationSize`) allows: one buffer where everything fits, as the
//! paper's one vertex array range; else the parts placed in order, each wholly
//! inside one buffer, a new buffer begun where the next part would pass the
//! limit. A part larger than one allocation is refused before anything is
//! created or uploaded: the caller splits such arrays into chunks first.

use super::buffer::{Buffer, BufferUsage, MemoryKind, Part};
use super::context::Gpu;
use crate::error::{Error, Result};
use crate::mem::FirstTouch;

/// Where a part lies: its buffer in the set, its byte offset there, its length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Place {
    pub buffer: usize,
    pub offset: u64,
    pub len: u64,
}

/// What filling parts in place took: the GPU copy through staging (ms; 0
/// where the buffers are mapped), and the first touch of mapped memory that is
/// the host's (ms: the fill's wall time times the first touch's share of its
/// blocks' time, [`FirstTouch`]), apart from the writing.
#[derive(Debug, Clone, Copy, Default)]
pub struct Filled {
    pub copy_ms: f64,
    pub first_touch_ms: f64,
}

impl std::ops::AddAssign for Filled {
    fn add_assign(&mut self, other: Filled) {
        self.copy_ms += other.copy_ms;
        self.first_touch_ms += other.first_touch_ms;
    }
}

/// Parts start at multiples of this (every binding-offset alignment divides it).
pub const PART_ALIGN: u64 = 256;

/// The placement of parts of `lens` bytes, in order, into buffers of at most
/// `max` bytes each, each part wholly in one; the first `together` parts in the
/// first buffer. Returns each part's place and each buffer's size.
pub fn place(lens: &[u64], max: u64, together: usize) -> Result<(Vec<Place>, Vec<u64>)> {
    let mut places = Vec::with_capacity(lens.len());
    let mut sizes = vec![0u64];
    for (i, &len) in lens.iter().enumerate() {
        if len > max {
            return Err(Error::limit(
                format!("part {i} of the buffer ({len} bytes)"),
                "maxMemoryAllocationSize",
                len,
                max,
            ));
        }
        let last = sizes.len() - 1;
        let mut offset = sizes[last].div_ceil(PART_ALIGN) * PART_ALIGN;
        if offset + len > max && sizes[last] > 0 {
            if i < together {
                let asked = lens[..together]
                    .iter()
                    .map(|l| l.div_ceil(PART_ALIGN))
                    .sum::<u64>()
                    * PART_ALIGN;
                return Err(Error::limit(
                    "the buffer's shared parts (bound by every chunk)",
                    "maxMemoryAllocationSize",
                    asked,
                    max,
                ));
            }
            sizes.push(0);
            offset = 0;
        }
        let buffer = sizes.len() - 1;
        places.push(Place {
            buffer,
            offset,
            len,
        });
        sizes[buffer] = offset + len;
    }
    Ok((places, sizes))
}

impl Gpu {
    /// Uploads `parts` into as few buffers as `maxMemoryAllocationSize` allows
    /// (see [`place`]; the first `together` parts in the first buffer); returns
    /// the buffers, each part's place and the GPU copy time (ms). Where every
    /// part fits one allocation this is [`Gpu::upload_parts`]: one buffer.
    pub fn upload_set(
        &self,
        parts: &[Part],
        together: usize,
        usage: BufferUsage,
        kind: MemoryKind,
        name: &str,
    ) -> Result<(Vec<Buffer>, Vec<Place>, f64)> {
        let lens: Vec<u64> = parts.iter().map(Part::len).collect();
        let (places, sizes) = place(&lens, self.caps.max_allocation, together)?;
        self.refuse_past_memory(name, sizes.iter().sum())?;
        let _step = crate::progress::step(&format!("uploading the {name}"));
        let mut buffers = Vec::with_capacity(sizes.len());
        let mut ms = 0.0;
        // Each buffer's parts are consecutive; `upload_parts` aligns them as
        // `place` did, so their offsets are the places'.
        let mut first = 0;
        for b in 0..sizes.len() {
            let end = first + places[first..].iter().take_while(|p| p.buffer == b).count();
            let label = if sizes.len() == 1 {
                name.to_string()
            } else {
                format!("{name} ({} of {})", b + 1, sizes.len())
            };
            let (buffer, offsets, t) =
                self.upload_parts(&parts[first..end], usage, kind, &label)?;
            if offsets
                .iter()
                .ne(places[first..end].iter().map(|p| &p.offset))
            {
                return Err(Error::Device(format!(
                    "'{label}': parts uploaded off their places"
                )));
            }
            ms += t;
            buffers.push(buffer);
            first = end;
        }
        Ok((buffers, places, ms))
    }

    /// Refuses `bytes` of buffers in all, before any is created, where they
    /// pass the device's largest device-local heap or, where the device's
    /// memory is the host's (lavapipe, whose heap size is a nominal 2 GiB that
    /// allocations pass), what the host has available.
    pub fn refuse_past_memory(&self, name: &str, bytes: u64) -> Result<()> {
        let what = || format!("the path's data ('{name}')");
        if let Some(heap) = self.caps.heap_bound {
            Gpu::within(what, "memoryHeapSize", bytes, heap)?;
        }
        match crate::mem::available().filter(|_| self.caps.memory_is_host) {
            Some(avail) => Gpu::within(what, "host memory available", bytes, avail),
            None => Ok(()),
        }
    }

    /// Fills the parts at `places` of `buffers` (rooms uploaded empty) by
    /// `fill`, which gets one slice per place, in order: in place where every
    /// buffer is host-mapped (lavapipe's device memory; no copy of its own),
    /// else in host memory of their size, then copied in through staging.
    /// `fill` writes its blocks through the [`FirstTouch`] it is given, so
    /// that mapped memory that is the host's is backed block by block and that
    /// first touch timed apart ([`Filled`]).
    pub fn fill_places(
        &self,
        buffers: &mut [Buffer],
        places: &[Place],
        fill: impl FnOnce(&mut [&mut [u8]], &FirstTouch),
    ) -> Result<Filled> {
        let mapped = places
            .iter()
            .all(|p| buffers[p.buffer].mapped_ref().is_some());
        if !mapped {
            let mut owned: Vec<Vec<u8>> =
                places.iter().map(|p| vec![0u8; p.len as usize]).collect();
            let mut slices: Vec<&mut [u8]> = owned.iter_mut().map(|v| v.as_mut_slice()).collect();
            fill(&mut slices, &FirstTouch::new(false));
            let mut copy_ms = 0.0;
            for (p, bytes) in places.iter().zip(&owned) {
                copy_ms += self.write_buffer(&mut buffers[p.buffer], p.offset, bytes)?;
            }
            return Ok(Filled {
                copy_ms,
                first_touch_ms: 0.0,
            });
        }
        // Each buffer's mapped bytes, carved into the places in offset order.
        let mut order: Vec<usize> = (0..places.len()).collect();
        order.sort_by_key(|&i| (places[i].buffer, places[i].offset));
        let mut maps: Vec<Option<(u64, &mut [u8])>> = buffers
            .iter_mut()
            .map(|b| b.mapped().map(|m| (0, m)))
            .collect();
        let mut carved: Vec<Option<&mut [u8]>> = (0..places.len()).map(|_| None).collect();
        for i in order {
            let p = places[i];
            let (at, rest) = maps[p.buffer]
                .take()
                .ok_or_else(|| Error::Device("a place's buffer is not mapped".into()))?;
            let rest = rest
                .get_mut((p.offset - at) as usize..)
                .ok_or_else(|| Error::Device("places overlap or lie past their buffer".into()))?;
            if (p.len as usize) > rest.len() {
                return Err(Error::Device("a place lies past its buffer".into()));
            }
            let (mine, after) = rest.split_at_mut(p.len as usize);
            carved[i] = Some(mine);
            maps[p.buffer] = Some((p.offset + p.len, after));
        }
        let mut slices: Vec<&mut [u8]> = carved.into_iter().flatten().collect();
        // Where the device's memory is the host's, its fresh pages are backed
        // block by block as they are written, timed apart from the writing.
        let touch = FirstTouch::new(self.caps.memory_is_host);
        let t = std::time::Instant::now();
        fill(&mut slices, &touch);
        Ok(Filled {
            copy_ms: 0.0,
            first_touch_ms: t.elapsed().as_secs_f64() * 1e3 * touch.share(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn everything_that_fits_goes_in_one_buffer() {
        let (p, sizes) = place(&[100, 300, 5], 4096, 1).unwrap();
        assert_eq!(sizes.len(), 1);
        assert_eq!(
            p.iter().map(|p| p.offset).collect::<Vec<_>>(),
            [0, 256, 768]
        );
    }

    #[test]
    fn parts_past_the_limit_begin_a_new_buffer_and_none_straddles() {
        let lens = [600, 600, 600, 100, 1000];
        let (p, sizes) = place(&lens, 1024, 1).unwrap();
        assert_eq!(sizes.len(), 4);
        for (pl, &len) in p.iter().zip(&lens) {
            assert!(pl.offset + len <= 1024 && pl.offset % PART_ALIGN == 0);
        }
        assert_eq!(p[3].buffer, p[2].buffer);
        assert!(sizes.iter().all(|&s| s <= 1024));
    }

    #[test]
    fn a_part_larger_than_one_allocation_is_refused() {
        let e = place(&[10, 2000], 1024, 1).unwrap_err().to_string();
        assert!(e.contains("maxMemoryAllocationSize"), "{e}");
        let e = place(&[600, 600, 10], 1024, 2).unwrap_err().to_string();
        assert!(e.contains("shared parts"), "{e}");
    }
}
