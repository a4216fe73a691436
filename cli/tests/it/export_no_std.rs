//! The exported controller without `std`: the thesis' holonomic robot exported as in
//! `export::the_thesis_holonomic_model_exports_and_matches_the_macro_path`, depended on with
//! `default-features = false` by a `#![no_std]` static library (its own panic handler and
//! global allocator, as firmware has), linked into a C program by the system's C compiler and
//! run on the host.
//!
//! The proof that nothing below the controller uses `std`: the library defines
//! `#[panic_handler]`, which a crate graph with `std` in it cannot (`std` defines one:
//! "duplicate lang item `panic_impl`"), and the program links without Rust's `std`. The
//! closed loop it runs is compared with the macro path's (`std`, glibc's `sin`/`cos`), to
//! 1e-9: a `no_std` build takes `sin` and `cos` from libm, which may differ in the last bits;
//! the measured difference is printed. The allocator counts: a step allocates nothing.

use std::path::Path;
use std::process::Command;

use super::export::{cargo, export_only, run, step_lines, thesis_reference, THESIS_CONFIG};

/// The `no_std` library: a counting allocator over C's `aligned_alloc`/`free`, a panic
/// handler that aborts, and `no_std_closed_loop`, the exported example's closed loop
/// (model as plant) writing states and controls for C to print.
const LIB_RS: &str = r#"#![no_std]

use core::alloc::{GlobalAlloc, Layout};
use core::sync::atomic::{AtomicUsize, Ordering};

use holonomic_controller::controller::PARAMS;
use holonomic_controller::nmpc_runtime::Model as _;
use holonomic_controller::{controller, Model, NU, NX};

extern "C" {
    fn aligned_alloc(align: usize, size: usize) -> *mut u8;
    fn free(p: *mut u8);
    fn abort() -> !;
}

/// Counts allocations (and reallocations) on top of C's allocator.
struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
static BYTES: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        BYTES.fetch_add(layout.size(), Ordering::Relaxed);
        let align = layout.align().max(16);
        let size = layout.size().div_ceil(align).max(1) * align;
        unsafe { aligned_alloc(align, size) }
    }

    unsafe fn dealloc(&self, p: *mut u8, _: Layout) {
        unsafe { free(p) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    unsafe { abort() }
}

/// The host's precompiled `core` is built for unwinding and names this symbol; with
/// `panic = "abort"` nothing unwinds, so it is never called (firmware targets ship a `core`
/// built for aborting, which does not name it).
#[no_mangle]
extern "C" fn rust_eh_personality() {}

/// `steps` closed-loop steps from `x0`: writes the state before each step to `xs`
/// (`steps·NX`), the control to `us` (`steps·NU`), the status codes to `status`, the
/// allocations and bytes of building the controller to `build` (2 entries) and the number of
/// allocations during the steps to `step_allocations`. Returns 0, or 1 if the controller
/// cannot be built, 2 if a step fails.
#[no_mangle]
pub unsafe extern "C" fn no_std_closed_loop(
    x0: *const f64,
    steps: usize,
    xs: *mut f64,
    us: *mut f64,
    status: *mut i32,
    build: *mut usize,
    step_allocations: *mut usize,
) -> i32 {
    let (a0, b0) = (ALLOCATIONS.load(Ordering::Relaxed), BYTES.load(Ordering::Relaxed));
    let Ok(mut c) = controller() else { return 1 };
    unsafe {
        *build = ALLOCATIONS.load(Ordering::Relaxed) - a0;
        *build.add(1) = BYTES.load(Ordering::Relaxed) - b0;
    }
    let (xs, us, status) = unsafe {
        (
            core::slice::from_raw_parts_mut(xs, steps * NX),
            core::slice::from_raw_parts_mut(us, steps * NU),
            core::slice::from_raw_parts_mut(status, steps),
        )
    };
    let mut x = [0.0; NX];
    x.copy_from_slice(unsafe { core::slice::from_raw_parts(x0, NX) });
    let dt = holonomic_controller::config().dt;
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for n in 0..steps {
        let mut u = [0.0; NU];
        let Ok(report) = c.step(&x, &PARAMS, &mut u) else { return 2 };
        xs[n * NX..(n + 1) * NX].copy_from_slice(&x);
        us[n * NU..(n + 1) * NU].copy_from_slice(&u);
        status[n] = report.status.code();
        let mut next = [0.0; NX];
        Model.dynamics(&x, &u, &PARAMS, dt, &mut next);
        x = next;
    }
    unsafe { *step_allocations = ALLOCATIONS.load(Ordering::Relaxed) - before };
    0
}
"#;

/// The C program: runs the loop and prints it as the C example does.
const MAIN_C: &str = r#"#include <math.h>
#include <stdio.h>
#include <stddef.h>
#include <stdint.h>

int32_t no_std_closed_loop(const double *x0, size_t steps, double *xs, double *us,
                           int32_t *status, size_t *build, size_t *step_allocations);

enum { NX = 3, NU = 3, STEPS = 20 };

static void print_array(const char *name, const double *v, int n) {
    printf(" %s = [", name);
    for (int i = 0; i < n; i++) {
        printf(i > 0 ? ", %.17g" : "%.17g", v[i]);
    }
    printf("]");
}

int main(void) {
    const double x0[NX] = {2.0, 2.0, 3.141592653589793};
    double xs[STEPS * NX], us[STEPS * NU];
    int32_t status[STEPS];
    size_t allocations = 99, build[2] = {0, 0};
    int32_t error = no_std_closed_loop(x0, STEPS, xs, us, status, build, &allocations);
    if (error != 0) {
        printf("error %d\n", (int)error);
        return 1;
    }
    for (int n = 0; n < STEPS; n++) {
        printf("step %d:", n);
        print_array("x", xs + n * NX, NX);
        print_array("u", us + n * NU, NU);
        printf(" status = %s\n", status[n] == 0 ? "Solved" : "other");
    }
    printf("building: %zu allocations, %zu bytes\n", build[0], build[1]);
    printf("allocations during steps: %zu\n", allocations);
    return 0;
}
"#;

#[test]
fn the_exported_controller_runs_without_std_and_allocates_nothing_per_step() {
    let dir = export_only(
        "no-std-holonomic",
        &super::export::model_file(),
        THESIS_CONFIG,
    );
    let base = dir.parent().unwrap().to_path_buf();
    let check = base.join("no-std-check");
    std::fs::create_dir_all(check.join("src")).unwrap();
    std::fs::write(
        check.join("Cargo.toml"),
        format!(
            r#"[package]
name = "no-std-check"
version = "0.1.0"
edition = "2021"
publish = false

[lib]
crate-type = ["staticlib"]

[dependencies]
holonomic-controller = {{ path = {:?}, default-features = false }}

[profile.dev]
panic = "abort"

[workspace]
"#,
            dir.display().to_string()
        ),
    )
    .unwrap();
    std::fs::write(check.join("src/lib.rs"), LIB_RS).unwrap();
    std::fs::write(check.join("main.c"), MAIN_C).unwrap();
    // The exported crate's lock file (this repository's) lets the build run offline.
    std::fs::copy(dir.join("Cargo.lock"), check.join("Cargo.lock")).unwrap();

    let target = base.join("no-std-check-target");
    run(cargo()
        .current_dir(&check)
        .env("CARGO_TARGET_DIR", &target)
        .env("CARGO_PROFILE_DEV_DEBUG", "line-tables-only")
        .args(["build", "--offline"]));
    // The exported crate itself, alone, as firmware's dependency would build it.
    run(cargo()
        .current_dir(&dir)
        .env("CARGO_TARGET_DIR", &target)
        .args(["build", "--offline", "--lib", "--no-default-features"]));

    let exe = base.join("no-std-closed-loop");
    let cc = std::env::var_os("CC").unwrap_or_else(|| "cc".into());
    run(Command::new(cc)
        .args(["-std=c99", "-Wall", "-Werror"])
        .arg(check.join("main.c"))
        .arg(target.join("debug/libno_std_check.a"))
        .args(["-lm", "-o"])
        .arg(&exe));
    assert_links_without_std(&exe);
    let output = run(&mut Command::new(&exe));
    assert!(output.contains("allocations during steps: 0\n"), "{output}");

    // The heap a controller needs, all of it taken when it is built.
    let building = output
        .lines()
        .find(|l| l.starts_with("building: "))
        .unwrap();
    println!("no_std controller (holonomic, N = 2): {building}");
    assert!(!building.starts_with("building: 0 "), "{building}");

    let lines = step_lines(&output);
    let reference = thesis_reference();
    assert_eq!(lines.len(), reference.len());
    let mut largest: f64 = 0.0;
    for (line, (x, u)) in lines.iter().zip(&reference) {
        assert!(line.contains("status = Solved"), "{line}");
        for (key, want) in [("x", x), ("u", u)] {
            let got = super::export::array_after(line, key);
            assert_eq!(got.len(), want.len());
            for (g, w) in got.iter().zip(want) {
                largest = largest.max((g - w).abs());
            }
        }
    }
    println!("no_std (libm) vs std closed loop: largest difference {largest:e}");
    assert!(largest <= 1e-9, "largest difference {largest:e}");
}

/// The program's symbols: nothing of Rust's `std` (its panic machinery, threads, I/O) is
/// linked in.
fn assert_links_without_std(exe: &Path) {
    let Ok(out) = Command::new("nm").arg("--demangle").arg(exe).output() else {
        return; // no binutils: the duplicate-panic-handler check above still holds
    };
    let symbols = String::from_utf8_lossy(&out.stdout);
    for std_symbol in ["std::panicking", "std::rt::", "std::thread", "std::io::"] {
        assert!(
            !symbols.contains(std_symbol),
            "{std_symbol} is linked into the no_std program"
        );
    }
}
