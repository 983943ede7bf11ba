//! VTK legacy output of a grid with point-vector arrays (ParaView).
