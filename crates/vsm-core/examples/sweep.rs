//! Print the PRBM and exact equilibria of the paper's Fig. 8 VSM over its dl range.
use vsm_core::BeltIdlerVsm;

fn main() -> Result<(), vsm_core::VsmError> {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let (l_b, phi_div, lo, hi) = match args.as_slice() {
        [a, b, c, d] => (*a, *b, *c, *d),
        _ => (2.0, 4.0, -2.0, 7.0),
    };
    let vsm = BeltIdlerVsm::new(10.0, l_b, std::f64::consts::PI / phi_div, 3.0, 1.0)?;
    println!("neutral dl = {:.4}", vsm.neutral_dl());
    for i in 0..=18 {
        let dl = lo + (hi - lo) * f64::from(i) / 18.0;
        match vsm.state_exact(dl) {
            Ok(e) => {
                let s = e.prbm;
                let j = vsm.joint_stiffness(dl)?;
                println!(
                    "dl {dl:6.2} th {:8.4} n {:7.3} g {:.4} KT {:.4} M {:8.4} a {:7.4} Kapp {:8.4} F {:7.4} bar {:.3} slr {:.3} it {} {} | ex F {:7.4} th0 {:8.4} it {} {} err F {:.4} P {:.4} | kj {:.5} tau {:.5}",
                    s.theta, s.n, s.gamma, s.k_theta, s.moment, s.alpha, s.k_app, s.tip_force,
                    s.beam_angle_ratio, s.screw_load_ratio, s.iterations, s.status,
                    e.tip_force, e.theta0, e.iterations, e.status, e.prbm_error.tip_force, e.prbm_error.idler,
                    j.stiffness, j.torque
                );
            }
            Err(err) => println!("dl {dl:6.2}: {err}"),
        }
    }
    Ok(())
}
