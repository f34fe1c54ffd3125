//! The binary's allocator: the system allocator, with transparent huge pages asked for on large
//! blocks.
//!
//! A cold modal analysis touches about 0.8 GB of fresh memory (Cholesky factor, Krylov basis,
//! matrices); with 4 KiB pages that is some 200,000 page faults, each charged to the memory
//! cgroup, and perf put 16% of a cold `optimizer modes` run in the fault handler. Marking blocks
//! of 4 MiB and more `MADV_HUGEPAGE` (Linux, where transparent huge pages are in `madvise` mode
//! by default on many distributions) makes the kernel back them with 2 MiB pages: 512x fewer
//! faults. Elsewhere, and if the kernel declines, this is the plain system allocator.

use std::alloc::{GlobalAlloc, Layout, System};

/// Blocks at least this large get the huge-page advice.
const HUGE_PAGE_THRESHOLD_BYTES: usize = 4 << 20;
const HUGE_PAGE_BYTES: usize = 2 << 20;

/// [`System`] plus `madvise(MADV_HUGEPAGE)` on large blocks (see the module doc).
pub struct HugePageAllocator;

unsafe impl GlobalAlloc for HugePageAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let ptr = unsafe { System.alloc(layout) };
        advise_huge_pages(ptr, layout.size());
        ptr
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // Ask before the zeroing touches the pages: calloc of a fresh mapping does not touch them,
        // so the first write faults in huge pages.
        let ptr = unsafe { System.alloc_zeroed(layout) };
        advise_huge_pages(ptr, layout.size());
        ptr
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let new = unsafe { System.realloc(ptr, layout, new_size) };
        advise_huge_pages(new, new_size);
        new
    }
}

/// Advises the whole 2 MiB pages inside `[ptr, ptr + size)`; the advice is only a hint.
fn advise_huge_pages(ptr: *mut u8, size: usize) {
    #[cfg(target_os = "linux")]
    if !ptr.is_null() && size >= HUGE_PAGE_THRESHOLD_BYTES {
        let start = (ptr as usize).next_multiple_of(HUGE_PAGE_BYTES);
        let end = (ptr as usize + size) / HUGE_PAGE_BYTES * HUGE_PAGE_BYTES;
        if end > start {
            // SAFETY: the range lies inside the block just allocated; madvise only changes how
            // the kernel backs it, never its contents, and a failure is harmless.
            unsafe {
                libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (ptr, size);
}
