//! Files, the first wing: what comes in from the lab and goes out to OpenSim. [`c3d`] reads
//! motion capture into genu's own [`trial::Trial`] (markers, analog channels, force plates and
//! their ground reaction as [`trial::Wrench`]es, filtered like the markers); [`trc`] and
//! [`sto`] read and write OpenSim's marker and table files; [`implant`] reads the instrumented
//! implant's load cells; [`stl`] reads surfaces into [`mesh::TriMesh`]; [`osim`] reads OpenSim
//! models (bodies, joints and their CustomJoint kinematics, muscles, marker sets, external
//! loads, scaling); [`inspect`] summarises any of these files; [`data`] finds the real data
//! recorded by others (`GENU_DATA`); [`text`] turns any text file into lines (LF, CRLF or
//! CR-only line ends, a UTF-8 byte-order mark) for every text reader. Every reader has its own error that names the file and,
//! where there is one, the line. Nothing here knows about contact points, muscles or devices.

pub mod c3d;
pub mod data;
pub mod implant;
pub mod inspect;
pub mod mesh;
pub mod osim;
pub mod stl;
pub mod sto;
pub mod text;
pub mod trc;
pub mod trial;
