"""The README's Library API example (tests/sim/test_examples.py keeps the two identical and checks
what it prints against the README)."""

from offboard import Measurement, Reference, build_controller, load_airframe, load_mission
from offboard.simulate import simulate

af = load_airframe("paper_hw")                       # config/airframes/paper_hw.yaml
ctrl = build_controller("ehgo-rls-di", af)           # gains: config/gains/paper_hw.yaml, dt 4 ms
meas = Measurement(t=0.0, position=[0.0, 0.0, -2.0], euler=[0.0, 0.0, 0.0])  # NED m, rad
ref = Reference(position=[0.0, 0.0, -2.0], yaw=0.0)  # velocity, acceleration default to 0
ctrl.reset(meas, ref)
cmd = ctrl.update(meas, ref)                         # one 4 ms period: no I/O, no clock
print(f"thrust {cmd.thrust:.3f} N  torque {cmd.torque.round(6)}  rates {cmd.body_rates.round(6)}")
print(sorted(cmd.estimates))

mission = load_mission("hold_circle_hold").with_origin([0.0, 0.0, -5.0], 0.0)
print(mission.reference(20.0).position.round(3))     # Reference at mission time 20 s

res = simulate("ehgo-rls-di", "hold_circle_hold", "paper_hw", "windy", seed=7, gains="paper_hw_ekf")
print({k: round(v, 3) for k, v in res.rmse.items()}, res.diverged)
