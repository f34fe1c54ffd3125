mod common;
use common::*;
use fmu_stage::fmi2::fmi2Status::fmi2OK;
use fmu_stage::variables::variables;

#[test]
fn smoke() {
    let dp = design();
    dp.validate().unwrap();
    let fmu = Fmu::instantiate(&dp);
    fmu.initialize();
    let vars = variables(&dp);
    let sp = vars.real_vr("setpoint.z").unwrap();
    let pos = vars.real_vr("position.z").unwrap();
    let tx = vars.real_vr("position.theta_x").unwrap();
    let q = vars.real_vr("q_flex[1]").unwrap();
    assert_eq!(fmu.set(sp, 1e-6), fmi2OK);
    let h = 1e-4;
    for k in 0..2000 {
        assert_eq!(fmu.step(k as f64 * h, h), fmi2OK, "{:?}", fmu.messages());
        if k % 100 == 0 {
            println!("{} {:?}", k as f64 * h, fmu.get(&[pos, tx, q]));
        }
    }
}
