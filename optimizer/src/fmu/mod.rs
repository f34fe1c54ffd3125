//! FMU packaging (export), loading (libloading importer) and stepping of stage FMUs.
