//! Files: the readers and writers of what genu reads (C3D, TRC, STO/MOT, the implant CSV, STL,
//! OpenSim models), genu's own trial and mesh types, and where the real data is found.

pub mod c3d;
pub mod data;
pub mod implant;
pub mod inspect;
pub mod mesh;
pub mod osim;
pub mod stl;
pub mod sto;
pub mod trc;
pub mod trial;
