//! `libfmu_drive_binary.so`, shipped as `binaries/linux64/drive.so` in the drive FMU: the 34 FMI
//! 2.0 Co-Simulation functions of [`fmu_drive::Drive`].

fmi2_cs::export_fmi2!(fmu_drive::Drive);
