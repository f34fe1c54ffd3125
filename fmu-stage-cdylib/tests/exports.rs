//! The built cdylib exports exactly the 34 FMI 2.0 Co-Simulation functions (fmpy and other
//! importers refuse a binary that lacks any of them, even for unsupported capabilities). Reads the
//! ELF dynamic symbol table of `libfmu_stage_binary.so` next to the test binary (System V gABI, ELF-64).

use std::path::PathBuf;

const FMI2_CS_FUNCTIONS: [&str; 34] = [
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
];

fn library() -> PathBuf {
    // The test binary lives in target/<profile>/deps/; cargo builds the cdylib for this test run
    // into that same folder (and uplifts it to target/<profile>/ only on `cargo build`, so the
    // uplifted copy may be stale). Prefer the fresh one.
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap();
    let fresh = deps.join("libfmu_stage_binary.so");
    if fresh.exists() {
        return fresh;
    }
    deps.parent().unwrap().join("libfmu_stage_binary.so")
}

fn u16_at(b: &[u8], at: usize) -> usize {
    u16::from_le_bytes(b[at..at + 2].try_into().unwrap()) as usize
}
fn u32_at(b: &[u8], at: usize) -> usize {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap()) as usize
}
fn u64_at(b: &[u8], at: usize) -> usize {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap()) as usize
}

/// Names of the defined global function symbols in `.dynsym`.
fn exported_functions(elf: &[u8]) -> Vec<String> {
    assert_eq!(&elf[..5], b"\x7fELF\x02", "ELF-64");
    let (shoff, shentsize, shnum) = (u64_at(elf, 0x28), u16_at(elf, 0x3a), u16_at(elf, 0x3c));
    let section = |i: usize| shoff + i * shentsize;
    let dynsym = (0..shnum)
        .map(section)
        .find(|&s| u32_at(elf, s + 4) == 11)
        .expect("SHT_DYNSYM");
    let strtab = section(u32_at(elf, dynsym + 0x28)); // sh_link
    let (sym_off, sym_size, sym_entsize) = (
        u64_at(elf, dynsym + 0x18),
        u64_at(elf, dynsym + 0x20),
        u64_at(elf, dynsym + 0x38),
    );
    let str_off = u64_at(elf, strtab + 0x18);
    let mut names = Vec::new();
    for sym in (sym_off..sym_off + sym_size).step_by(sym_entsize) {
        let (name, info, shndx) = (u32_at(elf, sym), elf[sym + 4], u16_at(elf, sym + 6));
        let (global, function) = (info >> 4 == 1, info & 0xf == 2);
        if global && function && shndx != 0 {
            let start = str_off + name;
            let end = start + elf[start..].iter().position(|&c| c == 0).unwrap();
            names.push(String::from_utf8_lossy(&elf[start..end]).into_owned());
        }
    }
    names
}

#[test]
fn the_cdylib_exports_the_34_fmi2_functions_and_nothing_else_of_its_own() {
    let path = library();
    let elf = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut exported = exported_functions(&elf);
    exported.sort();
    let mut expected: Vec<String> = FMI2_CS_FUNCTIONS.iter().map(|s| s.to_string()).collect();
    expected.sort();
    assert_eq!(exported, expected);
}
