//! VTK (.vtu) output of the mesh with every mode as point data, for ParaView.
