//! Numerical robustness of the strapdown chain (issue 6): huge time gaps
//! and absurd (finite) inputs give an error or a finite state, never a NaN
//! or infinite state returned as if it were a navigation solution.

use abins_attitude::{RateAlgorithm, RateSample};
use abins_navigation::{EarthModel, ImuInput, NavError, NavState, Strapdown};
use nalgebra::{UnitQuaternion, Vector3};

fn start() -> NavState {
    NavState {
        time_s: 0.0,
        lat_rad: 0.9,
        lon_rad: 0.5,
        alt_m: 200.0,
        v_n: Vector3::new(1.0, 0.0, 0.0),
        q_nb: UnitQuaternion::identity(),
    }
}

fn finite(s: &NavState) -> bool {
    [s.time_s, s.lat_rad, s.lon_rad, s.alt_m]
        .iter()
        .chain(s.v_n.iter())
        .chain(s.q_nb.coords.iter())
        .all(|x| x.is_finite())
}

#[test]
fn regress_gaps_and_absurd_inputs_give_an_error_or_a_finite_state() {
    let earths = [EarthModel::Wgs84 { gravity: Default::default() }, EarthModel::FlatLocal { gravity_mps2: 9.81 }];
    for earth in earths {
        for algorithm in [RateAlgorithm::Linear, RateAlgorithm::Quadratic] {
            for gap_s in [1.0, 3600.0, 1e6, 1e12, 1e300] {
                for (w, f) in [
                    (Vector3::zeros(), Vector3::new(0.0, 0.0, -9.81)),
                    (Vector3::new(1e4, -3e4, 2e4), Vector3::new(0.0, 0.0, -9.81)),
                    (Vector3::new(0.1, 0.0, 0.0), Vector3::new(1e9, -1e9, 1e9)),
                    (Vector3::new(1e150, 0.0, 0.0), Vector3::new(1e300, 0.0, 0.0)),
                ] {
                    let mut ins = Strapdown::try_new(start(), earth, ImuInput::Rates(algorithm)).unwrap();
                    let rest = Vector3::new(0.0, 0.0, -9.81);
                    for k in 0..5 {
                        let s = RateSample { time_s: k as f64 * 0.01, omega_ib_b: Vector3::zeros(), f_b: rest };
                        assert!(finite(ins.push_rate(&s).unwrap()));
                    }
                    let s = RateSample { time_s: 0.04 + gap_s, omega_ib_b: w, f_b: f };
                    match ins.push_rate(&s) {
                        Ok(state) => assert!(
                            finite(state),
                            "gap {gap_s} s, ω {:?}, f {:?}: {state:?}",
                            w.as_slice(),
                            f.as_slice()
                        ),
                        // Refused as a non-finite or out-of-range state.
                        Err(e) => assert!(
                            matches!(e, NavError::NonFinite { .. } | NavError::Latitude { .. }),
                            "gap {gap_s} s: {e}"
                        ),
                    }
                    // Whatever happened, the state the chain holds is finite.
                    assert!(
                        finite(ins.state()),
                        "gap {gap_s} s, ω {:?}, f {:?}: {:?}",
                        w.as_slice(),
                        f.as_slice(),
                        ins.state()
                    );
                }
            }
        }
    }
}
