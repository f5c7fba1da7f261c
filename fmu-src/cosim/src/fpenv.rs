//! The master's floating-point environment, kept against the FMUs it calls. The rounding mode,
//! flush-to-zero / denormals-are-zero and the exception masks are one register per thread
//! (x86_64: MXCSR, Intel SDM vol. 1, 10.2.3), shared by the master and every FMU it runs: an
//! FMU that calls `fesetround(FE_UPWARD)`, or a library built with `-ffast-math` (which sets
//! FTZ/DAZ when it is loaded), would change the master's own arithmetic (its time stamps, its
//! transformations) and so its results. After each call that can run the model the master reads
//! the control bits (one `stmxcsr` and a compare on the good path), and where an FMU changed
//! them it sets its own back and says so.
//!
//! On other architectures this is a documented no-op: [`control`] is always 0, so nothing is
//! ever seen as changed.

/// The control bits of MXCSR: DAZ (bit 6), the six exception masks (bits 7 to 12), the
/// rounding control (bits 13 and 14) and FTZ (bit 15). The bits below are the sticky exception
/// flags, which an FMU may set as any computation does; they change nothing.
#[cfg(target_arch = "x86_64")]
const CONTROL: u32 = 0xFFC0;
#[cfg(target_arch = "x86_64")]
const DAZ: u32 = 1 << 6;
#[cfg(target_arch = "x86_64")]
const MASKS: u32 = 0x3F << 7;
#[cfg(target_arch = "x86_64")]
const ROUNDING: u32 = 3 << 13;
#[cfg(target_arch = "x86_64")]
const FTZ: u32 = 1 << 15;

/// The control bits of this thread's floating-point environment now.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) fn control() -> u32 {
    let mut csr: u32 = 0;
    // SAFETY: stmxcsr stores the 32-bit MXCSR at the address given, a live u32 of this frame;
    // SSE is part of every x86_64 processor.
    unsafe { std::arch::asm!("stmxcsr [{}]", in(reg) &mut csr, options(nostack, preserves_flags)) };
    csr & CONTROL
}

/// The control bits of this thread's floating-point environment (none on this architecture).
#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
pub(crate) fn control() -> u32 {
    0
}

/// Sets the control bits back to `bits` (as [`control`] read them), the flags kept.
#[cfg(target_arch = "x86_64")]
pub(crate) fn restore(bits: u32) {
    let mut csr: u32 = 0;
    // SAFETY: as in `control`; ldmxcsr loads a value whose reserved bits (16 to 31) are those
    // just read, zero, so it cannot fault.
    unsafe {
        std::arch::asm!("stmxcsr [{}]", in(reg) &mut csr, options(nostack, preserves_flags));
        csr = (csr & !CONTROL) | (bits & CONTROL);
        std::arch::asm!("ldmxcsr [{}]", in(reg) &csr, options(nostack, preserves_flags));
    }
}

/// Nothing to set back on this architecture.
#[cfg(not(target_arch = "x86_64"))]
pub(crate) fn restore(_bits: u32) {}

/// What changed from the master's control bits `ours` to `theirs`, in words.
#[cfg(target_arch = "x86_64")]
pub(crate) fn describe(ours: u32, theirs: u32) -> String {
    let rounding = |b: u32| match (b & ROUNDING) >> 13 {
        0 => "to nearest",
        1 => "downward",
        2 => "upward",
        _ => "toward zero",
    };
    let on = |b: u32, bit: u32| if b & bit != 0 { "on" } else { "off" };
    let mut what = Vec::new();
    if (ours ^ theirs) & ROUNDING != 0 {
        what.push(format!("the rounding mode from {} to {}", rounding(ours), rounding(theirs)));
    }
    if (ours ^ theirs) & FTZ != 0 {
        what.push(format!("flush-to-zero from {} to {}", on(ours, FTZ), on(theirs, FTZ)));
    }
    if (ours ^ theirs) & DAZ != 0 {
        what.push(format!("denormals-are-zero from {} to {}", on(ours, DAZ), on(theirs, DAZ)));
    }
    if (ours ^ theirs) & MASKS != 0 {
        let names = ["invalid", "denormal", "divide-by-zero", "overflow", "underflow", "inexact"];
        let unmasked: Vec<&str> = names.iter().enumerate().filter(|(i, _)| (ours & !theirs) & (1 << (7 + i)) != 0).map(|(_, n)| *n).collect();
        let masked: Vec<&str> = names.iter().enumerate().filter(|(i, _)| (theirs & !ours) & (1 << (7 + i)) != 0).map(|(_, n)| *n).collect();
        if !unmasked.is_empty() {
            what.push(format!("unmasked the {} exception(s)", unmasked.join(", ")));
        }
        if !masked.is_empty() {
            what.push(format!("masked the {} exception(s)", masked.join(", ")));
        }
    }
    what.join("; ")
}

/// Never called on this architecture ([`control`] never differs).
#[cfg(not(target_arch = "x86_64"))]
pub(crate) fn describe(_ours: u32, _theirs: u32) -> String {
    String::new()
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;

    /// The words of each change, against the bits of the default environment (0x1F80: all
    /// exceptions masked, to nearest, FTZ and DAZ off).
    #[test]
    fn each_change_is_named() {
        let ours = 0x1F80;
        assert_eq!(describe(ours, ours | (2 << 13)), "the rounding mode from to nearest to upward");
        assert_eq!(describe(ours, ours | FTZ | DAZ), "flush-to-zero from off to on; denormals-are-zero from off to on");
        assert_eq!(describe(ours, ours & !(1 << 9)), "unmasked the divide-by-zero exception(s)");
    }

    /// A change is seen by `control` and undone by `restore`.
    #[test]
    fn restore_sets_the_bits_back() {
        let ours = control();
        restore(ours ^ (3 << 13));
        assert_eq!(control(), ours ^ (3 << 13));
        restore(ours);
        assert_eq!(control(), ours);
    }
}
