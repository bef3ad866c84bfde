//! Partial GPS fixes: the direction of one antenna baseline, or a heading alone. They aid
//! only the axes they observe; see [`Ahrs::correct_baseline`].

use super::{Ahrs, Attitude, BaselineFix, Correction, Rejection, Vector3, wrap_pi};

/// 99.9 % points of the chi-square distribution with 1 and 2 degrees of freedom: the gates of
/// heading-only and baseline fixes (the full fix's 3-dof point is [`Config::gate_chi2`]).
const GATE_CHI2_PARTIAL: [f64; 2] = [10.83, 13.82];

impl Ahrs {
    /// Measurement update from a baseline's direction or heading alone, stamped `t_ns`: a
    /// Kalman update of the observed directions only (1 or 2 rows), with the covariance
    /// propagated to the fix. Yaw counts as aided by any such fix; pitch when it has an
    /// elevation and the baseline points mostly fore–aft; roll when it has an elevation and
    /// points mostly across. The other axes coast, their 1σ growing, and the mode says so.
    ///
    /// # Errors
    /// A [`Rejection`] saying why the fix was not fused; it is also counted.
    pub fn correct_baseline(
        &mut self,
        t_ns: u64,
        fix: &BaselineFix,
    ) -> Result<Correction, Rejection> {
        self.correct_baseline_at(self.described_ns(t_ns), fix)
    }

    /// [`Ahrs::correct_baseline`] for the instant `t_ns` the fix describes.
    fn correct_baseline_at(
        &mut self,
        t_ns: u64,
        fix: &BaselineFix,
    ) -> Result<Correction, Rejection> {
        let body = Vector3::from(fix.body);
        let sigma_ok = fix
            .sigma_rad
            .is_none_or(|s| s.iter().all(|x| x.is_finite() && *x > 0.0));
        let finite = fix.heading_rad.is_finite()
            && fix.elevation_rad.is_none_or(f64::is_finite)
            && body.iter().all(|x| x.is_finite())
            && body.norm() > 1e-9
            && sigma_ok;
        self.admit(t_ns, fix.valid, finite)?;
        let Attitude::Quat(q) = self.att else {
            self.counters.gps_unusable += 1;
            return Err(Rejection::Unsupported);
        };
        if !self.initialized || self.failed {
            self.counters.gps_unusable += 1;
            return Err(Rejection::NeedsFullAttitude);
        }
        let b = body.normalize();
        let predicted = self.quaternion_at(t_ns, &q);
        let rot = predicted.to_rotation_matrix();
        let bn = rot * b;
        let horizontal2 = bn.x * bn.x + bn.y * bn.y;
        let measured_horizontal = fix.elevation_rad.is_none_or(|e| e.cos() > 0.087);
        if horizontal2 < 0.087 * 0.087 || !measured_horizontal {
            self.counters.gps_unusable += 1;
            return Err(Rejection::Geometry);
        }
        // d(nav baseline)/d(body-frame error) = −R [b×].
        let d_bn = -(rot.matrix() * b.cross_matrix());
        let heading_row = (Vector3::new(-bn.y, bn.x, 0.0) / horizontal2).transpose() * d_bn;
        let heading_innovation = wrap_pi(fix.heading_rad - bn.y.atan2(bn.x));
        let default_sigma = [
            self.cfg.noise.gps_sigma_rad[0],
            self.cfg.noise.gps_sigma_rad[1],
        ];
        let sigma = fix.sigma_rad.unwrap_or(default_sigma);
        self.fold_covariance(t_ns);
        let nis = match fix.elevation_rad {
            None => self.partial_update(
                &nalgebra::SMatrix::<f64, 1, 3>::from_row_slice(heading_row.as_slice()),
                &nalgebra::SVector::<f64, 1>::new(heading_innovation),
                &nalgebra::SVector::<f64, 1>::new(sigma[0] * sigma[0]),
            )?,
            Some(elevation) => {
                // Elevation = asin(−down): d/d(down) = −1/cos(elevation).
                let elev_pred = (-bn.z).clamp(-1.0, 1.0).asin();
                let elev_row = (Vector3::new(0.0, 0.0, -1.0 / elev_pred.cos())).transpose() * d_bn;
                let mut h = nalgebra::SMatrix::<f64, 2, 3>::zeros();
                h.row_mut(0).copy_from(&heading_row);
                h.row_mut(1).copy_from(&elev_row);
                self.partial_update(
                    &h,
                    &nalgebra::SVector::<f64, 2>::new(heading_innovation, elevation - elev_pred),
                    &nalgebra::SVector::<f64, 2>::new(sigma[0] * sigma[0], sigma[1] * sigma[1]),
                )?
            }
        };
        self.cov.t_ns = t_ns;
        self.cov.q_at_t = self.quaternion();
        self.cov.steady = false;
        self.aided_ns[0] = Some(t_ns);
        if fix.elevation_rad.is_some() {
            if b.x.abs() >= 0.5 {
                self.aided_ns[1] = Some(t_ns);
            }
            if b.y.abs() >= 0.5 {
                self.aided_ns[2] = Some(t_ns);
            }
        }
        self.counters.gps_accepted += 1;
        self.counters.gps_partial += 1;
        Ok(Correction::Partial { nis })
    }

    /// The update by `K` directions `h3` (rows of d(direction)/d(attitude error)) with
    /// innovations `z` and noise variances `r`: its test ratio, or why it was refused
    /// (counted).
    fn partial_update<const K: usize>(
        &mut self,
        h3: &nalgebra::SMatrix<f64, K, 3>,
        z: &nalgebra::SVector<f64, K>,
        r: &nalgebra::SVector<f64, K>,
    ) -> Result<f64, Rejection> {
        let r = nalgebra::SMatrix::<f64, K, K>::from_diagonal(r);
        // H touches the attitude alone: S = H_a P_aa H_aᵀ + R.
        let s = h3 * self.cov.p.fixed_view::<3, 3>(0, 0) * h3.transpose() + r;
        let s_inv = self.innovation_inverse(&s)?;
        let nis = (z.transpose() * s_inv * z)[(0, 0)];
        let passes = nis <= GATE_CHI2_PARTIAL[K - 1];
        if self.cfg.gating && !passes {
            self.counters.gps_gated += 1;
            return Err(Rejection::Gated { nis });
        }
        let m = super::rate_map::Measurement {
            h3: *h3,
            z: *z,
            r,
            s_inv,
        };
        // A partial fix does not carry the full fixes' slow error.
        self.update_attitude(&m, &nalgebra::SMatrix::zeros());
        Ok(nis)
    }
}
