"""payload_sim.simulator: truth() from the kept accelerations equals drone_kinematics."""
import numpy as np
from payload_common import params as schema
from payload_sim import dynamics as dyn
from payload_sim import simulator


def test_truth_matches_drone_kinematics_along_a_run():
    cfg = simulator.build(schema.defaults(schema.SIM))
    run = simulator.start(cfg)
    rng = np.random.default_rng(0)
    hover = dyn.hover_inputs(cfg.system, run.state)
    for _ in range(50):
        kin = simulator.truth(cfg, run)
        ref = dyn.drone_kinematics(cfg.system, run.state, run.acc)
        for name in ('pos_world', 'vel_world', 'acc_world'):
            np.testing.assert_allclose(getattr(kin, name), getattr(ref, name),
                                       rtol=0.0, atol=1e-12, err_msg=name)
        thrust = hover.thrust * (1.0 + 0.05 * rng.normal(size=4))
        run = simulator.advance(cfg, run, thrust, 0.05 * rng.normal(size=(4, 3)))
