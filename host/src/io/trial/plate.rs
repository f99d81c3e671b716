//! Force plates: geometry, and the ground reaction computed from their analog channels.
//!
//! # Plate axes
//! C3D numbers the four `corners_m` by quadrant of the plate's own axes: 1 (+x,+y), 2 (−x,+y),
//! 3 (−x,−y), 4 (+x,−y). So the plate x axis points from corner 2 to corner 1, y from corner 4 to
//! corner 1, and z = x × y points *down* into the plate. JW plate 2, corners (0,0), (0,400),
//! (600,400), (600,0) mm, has x = −Y, y = −X, z = −Z of the lab; every plate of the c3d.org
//! samples also has z down.
//!
//! # Channels
//! TYPE 2: Fx Fy Fz Mx My Mz in plate axes, moments about the measurement origin. TYPE 4: the
//! same after multiplying the six channels by `cal_matrix` (stored column-major in the file;
//! read the other way, Walk1.c3d's plate 1 would pull with −567 N). TYPE 3 (Kistler): FX12 FX34
//! FY14 FY23 FZ1 FZ2 FZ3 FZ4, the forces of the four sensors at (±a, ±b). The channels give the
//! load the plate exerts **on the subject**. On JW, Fz < 0 while loaded (upwards, as z points
//! down), and the horizontal force at heel strike points backwards (braking). The normal force
//! comes out positive on every plate of the c3d.org samples too.
//!
//! # ORIGIN (`origin_m`, plate axes)
//! TYPE 2 and 4: the vector from the measurement origin to the centre of the top surface. The
//! surface is above the transducer, so its z is ≤ 0; the reader negates a vector stored with
//! z > 0 (some writers use the opposite sign, e.g. gait-pig.c3d with +39 mm). TYPE 3: (a, b, az0),
//! the sensor offsets and the z of the top surface relative to the sensor plane (≤ 0).
//!
//! # Reported quantities ([`PlateSample`], lab frame, SI)
//! The ground reaction on the subject, its moment about the centre of the plate's top surface
//! ([`ForcePlate::centre_m`]), its component along the plate's upward normal, the centre of
//! pressure (the point of the surface plane about which the moment is normal to the surface) and
//! the free moment (that normal moment, positive counter-clockwise seen from above).

use super::Analog;

/// Vertical force below which the centre of pressure is not computed: it divides by that force.
pub const DEFAULT_COP_THRESHOLD_N: f64 = 20.0;

/// One force plate.
#[derive(Debug, Clone, PartialEq)]
pub struct ForcePlate {
    /// C3D plate TYPE: 2, 3 or 4.
    pub plate_type: u16,
    /// The four corners of the top surface in the lab frame, in the file's order (see the module
    /// docs for how they define the plate axes).
    pub corners_m: [[f64; 3]; 4],
    /// ORIGIN in plate axes (see the module docs); for TYPE 3 `(a, b, az0)`.
    pub origin_m: [f64; 3],
    /// 0-based indices into [`Analog::samples`] of the plate's channels: 6 for TYPE 2 and 4, 8 for
    /// TYPE 3, in the order of the module docs.
    pub channels: Vec<usize>,
    /// Factor from each channel's unit to SI (N, or N·m for moment channels); for TYPE 4 it
    /// applies after the calibration matrix, to its outputs.
    pub channel_to_si: Vec<f64>,
    /// TYPE 4 calibration matrix, `cal_matrix[output][channel]`.
    pub cal_matrix: Option<[[f64; 6]; 6]>,
}

/// The ground reaction of one plate at one instant (lab frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateSample {
    /// Force of the plate on the subject.
    pub force_n: [f64; 3],
    /// Moment of that force about the centre of the plate's top surface.
    pub moment_nm: [f64; 3],
    /// Component of `force_n` along the plate's upward normal (the vertical force for a level
    /// plate); positive while someone stands on it.
    pub normal_force_n: f64,
    /// Centre of pressure on the top surface; `None` while `normal_force_n` is at or below the
    /// threshold, or when the plate's moments are unknown.
    pub cop_m: Option<[f64; 3]>,
    /// Moment about the upward normal at the centre of pressure (`NaN` when `cop_m` is `None`).
    pub free_moment_nm: f64,
}

impl ForcePlate {
    /// Number of analog channels of a plate TYPE genu supports (`None` for the others).
    pub fn channel_count_for_type(plate_type: u16) -> Option<usize> {
        match plate_type {
            2 | 4 => Some(6),
            3 => Some(8),
            _ => None,
        }
    }

    /// Centre of the top surface: the mean of the corners.
    pub fn centre_m(&self) -> [f64; 3] {
        let mut c = [0.0; 3];
        for corner in &self.corners_m {
            c = add(c, scale(*corner, 0.25));
        }
        c
    }

    /// Plate x, y and z axes as unit vectors in the lab frame (y made orthogonal to x), or
    /// `None` when the corners do not span a plane.
    pub fn axes(&self) -> Option<[[f64; 3]; 3]> {
        let [c1, c2, _, c4] = self.corners_m;
        let x = unit(sub(c1, c2))?;
        let z = unit(cross(x, sub(c1, c4)))?;
        Some([x, cross(z, x), z])
    }

    /// Upward unit normal of the surface (−z of the plate) in the lab frame.
    pub fn up(&self) -> Option<[f64; 3]> {
        self.axes().map(|[_, _, z]| scale(z, -1.0))
    }

    /// Force and moment about the surface centre, in plate axes and SI units, from one value per
    /// channel (in the channels' own units). Moments are `NaN` for a TYPE 3 plate whose sensor
    /// offsets a or b are zero (unknown).
    pub fn wrench_in_plate(&self, values: &[f64]) -> ([f64; 3], [f64; 3]) {
        let v = |i: usize| values.get(i).copied().unwrap_or(f64::NAN);
        let si = |i: usize| self.channel_to_si.get(i).copied().unwrap_or(f64::NAN);
        let (force, moment_at_origin, origin) = match self.plate_type {
            3 => {
                let f: Vec<f64> = (0..8).map(|i| v(i) * si(i)).collect();
                let [a, b, az0] = self.origin_m;
                let force = [f[0] + f[1], f[2] + f[3], f[4] + f[5] + f[6] + f[7]];
                let moment = if a == 0.0 || b == 0.0 {
                    [f64::NAN; 3]
                } else {
                    // Sensors 1..4 at (a, b), (−a, b), (−a, −b), (a, −b) in the sensor plane.
                    [
                        b * (f[4] + f[5] - f[6] - f[7]),
                        a * (-f[4] + f[5] + f[6] - f[7]),
                        b * (f[1] - f[0]) + a * (f[2] - f[3]),
                    ]
                };
                (force, moment, [0.0, 0.0, az0])
            }
            _ => {
                let mut w = [0.0; 6];
                for (i, wi) in w.iter_mut().enumerate() {
                    let raw = match &self.cal_matrix {
                        Some(m) => (0..6).map(|j| m[i][j] * v(j)).sum(),
                        None => v(i),
                    };
                    *wi = raw * si(i);
                }
                ([w[0], w[1], w[2]], [w[3], w[4], w[5]], self.origin_m)
            }
        };
        // Moment about the surface centre C = O + origin: M_C = M_O + (O − C) × F.
        (force, sub(moment_at_origin, cross(origin, force)))
    }

    /// The ground reaction for one set of channel values; the centre of pressure only when the
    /// normal force exceeds `min_normal_force_n`.
    pub fn sample(&self, values: &[f64], min_normal_force_n: f64) -> PlateSample {
        let Some(axes) = self.axes() else {
            return PlateSample::unknown();
        };
        let (force_p, moment_p) = self.wrench_in_plate(values);
        let force_n = to_lab(axes, force_p);
        let moment_nm = to_lab(axes, moment_p);
        PlateSample::from_wrench(
            force_n,
            moment_nm,
            self.centre_m(),
            scale(axes[2], -1.0),
            min_normal_force_n,
        )
    }

    /// One sample per analog sample.
    pub fn samples(&self, analog: &Analog, min_normal_force_n: f64) -> Vec<PlateSample> {
        let columns = self.columns(analog);
        let mut values = vec![0.0; columns.len()];
        (0..analog.sample_count())
            .map(|s| {
                for (v, col) in values.iter_mut().zip(&columns) {
                    *v = col.and_then(|c| c.get(s)).copied().unwrap_or(f64::NAN);
                }
                self.sample(&values, min_normal_force_n)
            })
            .collect()
    }

    /// One sample per point frame, from the mean of the channels over the frame's analog samples.
    pub fn frames(&self, analog: &Analog, min_normal_force_n: f64) -> Vec<PlateSample> {
        let per_frame = analog.samples_per_frame;
        if per_frame == 0 {
            return Vec::new();
        }
        let columns = self.columns(analog);
        let mut values = vec![0.0; columns.len()];
        (0..analog.sample_count() / per_frame)
            .map(|f| {
                for (v, col) in values.iter_mut().zip(&columns) {
                    *v = col
                        .and_then(|c| c.get(f * per_frame..(f + 1) * per_frame))
                        .map_or(f64::NAN, |s| s.iter().sum::<f64>() / per_frame as f64);
                }
                self.sample(&values, min_normal_force_n)
            })
            .collect()
    }

    fn columns<'a>(&self, analog: &'a Analog) -> Vec<Option<&'a [f64]>> {
        self.channels.iter().map(|&c| analog.channel(c)).collect()
    }
}

impl PlateSample {
    /// The sample of a ground reaction given as its force and its moment about the surface
    /// centre `centre_m` of a plate with upward unit normal `up` (lab frame): the centre of
    /// pressure and free moment only when the normal force exceeds `min_normal_force_n`.
    pub fn from_wrench(
        force_n: [f64; 3],
        moment_nm: [f64; 3],
        centre_m: [f64; 3],
        up: [f64; 3],
        min_normal_force_n: f64,
    ) -> Self {
        let normal_force_n = dot(force_n, up);
        let mut sample = PlateSample {
            force_n,
            moment_nm,
            normal_force_n,
            cop_m: None,
            free_moment_nm: f64::NAN,
        };
        if normal_force_n > min_normal_force_n && moment_nm.iter().all(|m| m.is_finite()) {
            // With r = CoP − C in the surface plane: M = r × F + T·up, so up × M = r (up · F).
            let r = scale(cross(up, moment_nm), 1.0 / normal_force_n);
            sample.cop_m = Some(add(centre_m, r));
            sample.free_moment_nm = dot(sub(moment_nm, cross(r, force_n)), up);
        }
        sample
    }

    fn unknown() -> Self {
        PlateSample {
            force_n: [f64::NAN; 3],
            moment_nm: [f64::NAN; 3],
            normal_force_n: f64::NAN,
            cop_m: None,
            free_moment_nm: f64::NAN,
        }
    }
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn scale(a: [f64; 3], k: f64) -> [f64; 3] {
    [a[0] * k, a[1] * k, a[2] * k]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn unit(a: [f64; 3]) -> Option<[f64; 3]> {
    let n = dot(a, a).sqrt();
    (n > 0.0 && n.is_finite()).then(|| scale(a, 1.0 / n))
}

fn to_lab(axes: [[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    add(
        add(scale(axes[0], v[0]), scale(axes[1], v[1])),
        scale(axes[2], v[2]),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// JW plate 2: x 0…600, y 0…400 mm, surface at z = −6 mm; plate x = −Y, y = −X, z = −Z.
    fn jw_plate2(plate_type: u16, origin_m: [f64; 3]) -> ForcePlate {
        let z = -0.006;
        ForcePlate {
            plate_type,
            corners_m: [[0.0, 0.0, z], [0.0, 0.4, z], [0.6, 0.4, z], [0.6, 0.0, z]],
            origin_m,
            channels: (0..ForcePlate::channel_count_for_type(plate_type).unwrap()).collect(),
            channel_to_si: vec![1.0; 8],
            cal_matrix: None,
        }
    }

    fn lab_to_plate(plate: &ForcePlate, v: [f64; 3]) -> [f64; 3] {
        let axes = plate.axes().unwrap();
        [dot(axes[0], v), dot(axes[1], v), dot(axes[2], v)]
    }

    /// Channels (plate axes, about the measurement origin) of a known reaction: force `f` (lab)
    /// applied at `cop` (lab, on the surface) plus a free moment `t` about the upward normal.
    fn type2_channels(plate: &ForcePlate, f: [f64; 3], cop: [f64; 3], t: f64) -> [f64; 6] {
        let up = plate.up().unwrap();
        let m_centre = add(cross(sub(cop, plate.centre_m()), f), scale(up, t));
        let fp = lab_to_plate(plate, f);
        // M_O = M_C + (C − O) × F with C − O = origin (plate axes).
        let mp = add(lab_to_plate(plate, m_centre), cross(plate.origin_m, fp));
        [fp[0], fp[1], fp[2], mp[0], mp[1], mp[2]]
    }

    fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
        (0..3).all(|i| (a[i] - b[i]).abs() <= tol)
    }

    #[test]
    fn axes_follow_the_c3d_corner_numbering() {
        let p = jw_plate2(2, [0.0; 3]);
        let [x, y, z] = p.axes().unwrap();
        assert!(close(x, [0.0, -1.0, 0.0], 1e-12));
        assert!(close(y, [-1.0, 0.0, 0.0], 1e-12));
        assert!(close(z, [0.0, 0.0, -1.0], 1e-12));
        assert!(close(p.centre_m(), [0.3, 0.2, -0.006], 1e-12));
        let flat = ForcePlate {
            corners_m: [[0.0; 3]; 4],
            ..p
        };
        assert!(flat.axes().is_none());
        assert!(flat.sample(&[0.0; 6], 20.0).normal_force_n.is_nan());
    }

    #[test]
    fn type2_recovers_a_known_cop_and_free_moment_with_a_transducer_offset() {
        let p = jw_plate2(2, [0.003, -0.002, -0.040]);
        let f = [35.0, -80.0, 700.0];
        let cop = [0.451, 0.262, -0.006];
        let ch = type2_channels(&p, f, cop, 1.5);
        let s = p.sample(&ch, DEFAULT_COP_THRESHOLD_N);
        assert!(close(s.force_n, f, 1e-9));
        assert!((s.normal_force_n - 700.0).abs() < 1e-9);
        assert!(close(s.cop_m.unwrap(), cop, 1e-12));
        assert!((s.free_moment_nm - 1.5).abs() < 1e-9);
        // The moment is about the surface centre: transporting it to the CoP leaves the normal part.
        let m_cop = sub(s.moment_nm, cross(sub(cop, p.centre_m()), s.force_n));
        assert!(close(m_cop, [0.0, 0.0, 1.5], 1e-9));
    }

    #[test]
    fn cop_only_above_the_threshold() {
        let p = jw_plate2(2, [0.0; 3]);
        let ch = type2_channels(&p, [0.0, 0.0, 20.0], [0.1, 0.1, -0.006], 0.0);
        let at = p.sample(&ch, 20.0);
        assert!(at.cop_m.is_none() && at.free_moment_nm.is_nan());
        assert!(p.sample(&ch, 19.9).cop_m.is_some());
        // Pulling on the plate (negative normal force) never gives a CoP.
        let pull = type2_channels(&p, [0.0, 0.0, -300.0], [0.1, 0.1, -0.006], 0.0);
        assert!(p.sample(&pull, 20.0).cop_m.is_none());
    }

    #[test]
    fn type4_applies_the_calibration_matrix_before_the_units() {
        let mut p = jw_plate2(4, [0.0, 0.0, -0.037]);
        // An invertible cross-talk matrix and its effect: channels = C⁻¹ · wrench.
        let mut c = [[0.0; 6]; 6];
        for (i, row) in c.iter_mut().enumerate() {
            row[i] = 2.0 + i as f64;
        }
        c[0][4] = 0.3; // Fx picks up a little of the My channel.
        c[1][3] = -0.2;
        p.cal_matrix = Some(c);
        p.channel_to_si = vec![1.0, 1.0, 1.0, 1e-3, 1e-3, 1e-3]; // moments in N·mm
        let f = [-60.0, 20.0, 650.0];
        let cop = [0.2, 0.15, -0.006];
        let w = type2_channels(&p, f, cop, -0.8);
        let mut target = w;
        for m in &mut target[3..] {
            *m *= 1e3; // what the calibrated N·mm outputs must read
        }
        // Solve C · ch = target (C is upper-triangular here).
        let mut ch = [0.0; 6];
        for i in (0..6).rev() {
            let rest: f64 = (i + 1..6).map(|j| c[i][j] * ch[j]).sum();
            ch[i] = (target[i] - rest) / c[i][i];
        }
        let s = p.sample(&ch, DEFAULT_COP_THRESHOLD_N);
        assert!(close(s.force_n, f, 1e-9));
        assert!(close(s.cop_m.unwrap(), cop, 1e-12));
        assert!((s.free_moment_nm + 0.8).abs() < 1e-9);
    }

    #[test]
    fn type3_kistler_channels_match_the_sensor_geometry() {
        // a = 0.12, b = 0.2 m; the top surface is 0.05 m above the sensor plane (az0 = −0.05).
        let (a, b, az0) = (0.12, 0.2, -0.05);
        let kistler = jw_plate2(3, [a, b, az0]);
        // 3-D forces of sensors 1..4 at (a, b), (−a, b), (−a, −b), (a, −b) on the subject (z down).
        let pos = [[a, b, 0.0], [-a, b, 0.0], [-a, -b, 0.0], [a, -b, 0.0]];
        let f = [
            [12.0, -3.0, -310.0],
            [8.0, 5.0, -95.0],
            [-4.0, 6.0, -52.0],
            [9.0, -2.0, -240.0],
        ];
        let mut force = [0.0; 3];
        let mut moment = [0.0; 3];
        for i in 0..4 {
            force = add(force, f[i]);
            moment = add(moment, cross(pos[i], f[i]));
        }
        // C3D TYPE 3 channels: FX12 FX34 FY14 FY23 FZ1..FZ4.
        let ch = [
            f[0][0] + f[1][0],
            f[2][0] + f[3][0],
            f[0][1] + f[3][1],
            f[1][1] + f[2][1],
            f[0][2],
            f[1][2],
            f[2][2],
            f[3][2],
        ];
        // The same wrench on a TYPE 2 plate whose measurement origin is the sensor-plane centre.
        let six = jw_plate2(2, [0.0, 0.0, az0]);
        let expected = six.sample(
            &[
                force[0], force[1], force[2], moment[0], moment[1], moment[2],
            ],
            20.0,
        );
        let got = kistler.sample(&ch, 20.0);
        assert!(close(got.force_n, expected.force_n, 1e-9));
        assert!(close(got.moment_nm, expected.moment_nm, 1e-9));
        assert!(close(got.cop_m.unwrap(), expected.cop_m.unwrap(), 1e-12));
        assert!((got.free_moment_nm - expected.free_moment_nm).abs() < 1e-9);
        assert!((got.normal_force_n - 697.0).abs() < 1e-9);
        // Vertical loads alone put the CoP at the force-weighted mean of the sensor positions.
        let vertical = [0.0, 0.0, 0.0, 0.0, -300.0, -100.0, -50.0, -250.0];
        let cop = kistler.sample(&vertical, 20.0).cop_m.unwrap();
        let xp = (a * 300.0 - a * 100.0 - a * 50.0 + a * 250.0) / 700.0;
        let yp = (b * 300.0 + b * 100.0 - b * 50.0 - b * 250.0) / 700.0;
        // Plate x = −Y, y = −X about the centre (0.3, 0.2).
        assert!(close(cop, [0.3 - yp, 0.2 - xp, -0.006], 1e-12));
    }

    #[test]
    fn type3_without_sensor_offsets_has_no_moments() {
        let p = jw_plate2(3, [0.0, 0.0, 0.0]);
        let s = p.sample(&[1.0, 1.0, 1.0, 1.0, -100.0, -100.0, -100.0, -100.0], 20.0);
        assert!((s.normal_force_n - 400.0).abs() < 1e-9);
        assert!(s.cop_m.is_none() && s.moment_nm[0].is_nan());
    }

    #[test]
    fn frames_average_the_analog_samples_of_each_frame() {
        let p = jw_plate2(2, [0.0; 3]);
        let a = ch_for(&p, [0.0, 0.0, 500.0], [0.2, 0.1, -0.006]);
        let b = ch_for(&p, [0.0, 0.0, 500.0], [0.4, 0.3, -0.006]);
        let analog = Analog {
            labels: vec![String::new(); 6],
            units: vec![String::new(); 6],
            rate_hz: 240.0,
            samples_per_frame: 2,
            samples: (0..6).map(|i| vec![a[i], b[i], a[i], a[i]]).collect(),
        };
        let per_sample = p.samples(&analog, 20.0);
        assert_eq!(per_sample.len(), 4);
        let frames = p.frames(&analog, 20.0);
        assert_eq!(frames.len(), 2);
        assert!(close(frames[0].cop_m.unwrap(), [0.3, 0.2, -0.006], 1e-12));
        assert!(close(frames[1].cop_m.unwrap(), [0.2, 0.1, -0.006], 1e-12));
        // A channel index beyond the analog data gives NaN, not a panic.
        let broken = ForcePlate {
            channels: vec![0, 1, 2, 3, 4, 99],
            ..p
        };
        assert!(broken.frames(&analog, 20.0)[0].cop_m.is_none());
    }

    fn ch_for(p: &ForcePlate, f: [f64; 3], cop: [f64; 3]) -> [f64; 6] {
        type2_channels(p, f, cop, 0.0)
    }
}
