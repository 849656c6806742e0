# PX4 parameters the bundled vehicle exposes (MAVLink parameter protocol) and its autopilot
# (sim/autopilot.py) reads. Names, meanings, units and defaults follow PX4 v1.14; where the
# default differs from PX4's, the line says why. Loaded by sim/params.py (PARAM_SET checks
# type and [min, max]); MPC_THR_HOVER is replaced by the airframe's hover thrust m g / (4 f_max).
source: "PX4 v1.14 parameter reference (commander, navigator, mc_pos_control, mc_att_control, mc_rate_control, land_detector)"
params:
  # --- commander: offboard, failsafe, arming
  COM_OF_LOSS_T: {default: 1.0, type: float, min: 0.0, max: 60.0, unit: s,
                  description: "offboard setpoints missing this long -> offboard-loss failsafe"}
  COM_OBL_RC_ACT: {default: 4, type: int, min: 0, max: 7,
                   description: "offboard loss action: 0 position, 1 altitude, 2 manual, 3 return, 4 land, 5 hold, 6 terminate, 7 disarm. PX4 default 0 (position mode needs RC sticks; this vehicle has none, so 0-3 fly as hold-then-land); 4 here so the default is hold, then land"}
  COM_FAIL_ACT_T: {default: 5.0, type: float, min: 0.0, max: 25.0, unit: s,
                   description: "failsafe hold before the action (land) starts"}
  COM_DISARM_LAND: {default: 2.0, type: float, min: -1.0, max: 20.0, unit: s,
                    description: "auto-disarm this long after landing (<= 0 disables)"}
  COM_DISARM_PRFLT: {default: 10.0, type: float, min: -1.0, max: 30.0, unit: s,
                     description: "auto-disarm if armed on the ground without taking off (<= 0 disables)"}
  # --- navigator: takeoff and land
  MIS_TAKEOFF_ALT: {default: 2.5, type: float, min: 0.0, max: 100.0, unit: m,
                    description: "takeoff altitude above home"}
  NAV_MC_ALT_RAD: {default: 0.8, type: float, min: 0.05, max: 10.0, unit: m,
                   description: "altitude acceptance: takeoff is complete within this of its altitude"}
  MPC_TKO_SPEED: {default: 1.5, type: float, min: 1.0, max: 5.0, unit: m/s,
                  description: "takeoff climb speed"}
  MPC_LAND_SPEED: {default: 0.7, type: float, min: 0.6, max: 3.0, unit: m/s,
                   description: "landing descent speed"}
  LNDMC_TRIG_TIME: {default: 1.0, type: float, min: 0.1, max: 10.0, unit: s,
                    description: "ground contact this long -> landed"}
  # --- read by `offboard check` (offboard/app/preflight.py) only; PX4 main 2026-03 meaning
  NAV_DLL_ACT: {default: 0, type: int, min: 0, max: 6,
                description: "ground station link loss action: 0 disabled, 1 hold, 2 return, 3 land, 5 terminate, 6 disarm"}
  # --- multicopter position control (normalised thrust, accelerations in m/s^2)
  MPC_THR_HOVER: {default: 0.5, type: float, min: 0.1, max: 0.8,
                  description: "hover thrust, normalised (seeded from the airframe)"}
  MPC_THR_MIN: {default: 0.12, type: float, min: 0.05, max: 1.0, description: "minimum collective thrust in flight"}
  MPC_THR_MAX: {default: 1.0, type: float, min: 0.0, max: 1.0, description: "maximum collective thrust"}
  MPC_THR_XY_MARG: {default: 0.3, type: float, min: 0.0, max: 0.5, description: "horizontal thrust margin"}
  MPC_ACC_DECOUPLE: {default: 1, type: int, min: 0, max: 1,
                     description: "1: tilt from horizontal acceleration against g only; 0: against g - a_z"}
  MPC_TILTMAX_AIR: {default: 45.0, type: float, min: 20.0, max: 89.0, unit: deg, description: "maximum tilt"}
  MPC_XY_P: {default: 0.95, type: float, min: 0.0, max: 2.0, unit: 1/s, description: "horizontal position P"}
  MPC_Z_P: {default: 1.0, type: float, min: 0.0, max: 1.5, unit: 1/s, description: "vertical position P"}
  MPC_XY_VEL_P_ACC: {default: 1.8, type: float, min: 1.2, max: 5.0, description: "horizontal velocity P"}
  MPC_XY_VEL_I_ACC: {default: 0.4, type: float, min: 0.0, max: 60.0, description: "horizontal velocity I"}
  MPC_XY_VEL_D_ACC: {default: 0.2, type: float, min: 0.1, max: 2.0, description: "horizontal velocity D"}
  MPC_Z_VEL_P_ACC: {default: 4.0, type: float, min: 2.0, max: 15.0, description: "vertical velocity P"}
  MPC_Z_VEL_I_ACC: {default: 2.0, type: float, min: 0.2, max: 3.0, description: "vertical velocity I"}
  MPC_Z_VEL_D_ACC: {default: 0.0, type: float, min: 0.0, max: 2.0, description: "vertical velocity D"}
  MPC_XY_VEL_MAX: {default: 12.0, type: float, min: 0.0, max: 20.0, unit: m/s, description: "horizontal speed limit"}
  MPC_Z_VEL_MAX_UP: {default: 3.0, type: float, min: 0.5, max: 8.0, unit: m/s, description: "climb speed limit"}
  MPC_Z_VEL_MAX_DN: {default: 1.5, type: float, min: 0.5, max: 4.0, unit: m/s, description: "descent speed limit"}
  # --- multicopter attitude control
  MC_ROLL_P: {default: 6.5, type: float, min: 0.0, max: 12.0, unit: 1/s, description: "roll attitude P"}
  MC_PITCH_P: {default: 6.5, type: float, min: 0.0, max: 12.0, unit: 1/s, description: "pitch attitude P"}
  MC_YAW_P: {default: 2.8, type: float, min: 0.0, max: 5.0, unit: 1/s, description: "yaw attitude P"}
  MC_YAW_WEIGHT: {default: 0.4, type: float, min: 0.0, max: 1.0, description: "yaw weight against roll/pitch"}
  MC_ROLLRATE_MAX: {default: 220.0, type: float, min: 0.0, max: 1800.0, unit: deg/s, description: "roll rate limit"}
  MC_PITCHRATE_MAX: {default: 220.0, type: float, min: 0.0, max: 1800.0, unit: deg/s, description: "pitch rate limit"}
  MC_YAWRATE_MAX: {default: 200.0, type: float, min: 0.0, max: 1800.0, unit: deg/s, description: "yaw rate limit"}
  # --- multicopter rate control (PX4-normalised torque per rad/s; 1 unit = the torque PX4's
  #     control allocator gives per unit, offboard.allocation.px4_torque_scale)
  MC_ROLLRATE_P: {default: 0.15, type: float, min: 0.01, max: 0.5, description: "roll rate P"}
  MC_ROLLRATE_I: {default: 0.2, type: float, min: 0.0, max: 10.0, description: "roll rate I"}
  MC_ROLLRATE_D: {default: 0.003, type: float, min: 0.0, max: 0.01, description: "roll rate D"}
  MC_ROLLRATE_FF: {default: 0.0, type: float, min: 0.0, max: 1.0, description: "roll rate feedforward"}
  MC_ROLLRATE_K: {default: 1.0, type: float, min: 0.01, max: 5.0, description: "roll rate gain multiplier"}
  MC_RR_INT_LIM: {default: 0.3, type: float, min: 0.0, max: 1.0, description: "roll rate integrator limit"}
  MC_PITCHRATE_P: {default: 0.15, type: float, min: 0.01, max: 0.6, description: "pitch rate P"}
  MC_PITCHRATE_I: {default: 0.2, type: float, min: 0.0, max: 10.0, description: "pitch rate I"}
  MC_PITCHRATE_D: {default: 0.003, type: float, min: 0.0, max: 0.01, description: "pitch rate D"}
  MC_PITCHRATE_FF: {default: 0.0, type: float, min: 0.0, max: 1.0, description: "pitch rate feedforward"}
  MC_PITCHRATE_K: {default: 1.0, type: float, min: 0.01, max: 5.0, description: "pitch rate gain multiplier"}
  MC_PR_INT_LIM: {default: 0.3, type: float, min: 0.0, max: 1.0, description: "pitch rate integrator limit"}
  MC_YAWRATE_P: {default: 0.2, type: float, min: 0.0, max: 0.6, description: "yaw rate P"}
  MC_YAWRATE_I: {default: 0.1, type: float, min: 0.0, max: 10.0, description: "yaw rate I"}
  MC_YAWRATE_D: {default: 0.0, type: float, min: 0.0, max: 0.01, description: "yaw rate D"}
  MC_YAWRATE_FF: {default: 0.0, type: float, min: 0.0, max: 1.0, description: "yaw rate feedforward"}
  MC_YAWRATE_K: {default: 1.0, type: float, min: 0.01, max: 5.0, description: "yaw rate gain multiplier"}
  MC_YAW_TQ_CUTOFF: {default: 2.0, type: float, min: 0.0, max: 10.0, unit: Hz, description: "yaw torque low-pass cutoff (PX4 MulticopterRateControl)"}
  MC_YR_INT_LIM: {default: 0.3, type: float, min: 0.0, max: 1.0, description: "yaw rate integrator limit"}
  # --- the pilot's side: joystick, position mode, manual-control loss (PX4 main 02e73e3b6f48)
  COM_RC_LOSS_T: {default: 0.5, type: float, min: 0.0, max: 35.0, unit: s,
                  description: "manual control (RC / MANUAL_CONTROL) silent this long -> lost"}
  COM_RCL_EXCEPT: {default: 0, type: int, min: 0, max: 15,
                   description: "manual-control loss ignored in: bit 0 mission, bit 1 auto modes (hold, takeoff, land, return), bit 2 offboard"}
  NAV_RCL_ACT: {default: 2, type: int, min: 0, max: 6,
                description: "manual-control loss action: 0 none, 1 hold, 2 return, 3 land, 5 terminate, 6 disarm"}
  MAN_DEADZONE: {default: 0.1, type: float, min: 0.0, max: 1.0,
                 description: "stick deadzone (fraction of full deflection)"}
  MPC_VEL_MANUAL: {default: 10.0, type: float, min: 3.0, max: 20.0, unit: m/s,
                   description: "position mode: horizontal speed at full stick"}
  MPC_MAN_Y_MAX: {default: 150.0, type: float, min: 0.0, max: 400.0, unit: deg/s,
                  description: "position mode: yaw rate at full stick"}
  MPC_HOLD_MAX_XY: {default: 0.8, type: float, min: 0.0, max: 3.0, unit: m/s,
                    description: "position mode: lock the position once slower than this"}
  MPC_HOLD_MAX_Z: {default: 0.6, type: float, min: 0.0, max: 3.0, unit: m/s,
                   description: "position mode: lock the altitude once slower than this"}
  # --- return (navigator rtl.cpp; multicopter defaults of rc.mc_defaults)
  RTL_RETURN_ALT: {default: 30.0, type: float, min: 0.0, max: 150.0, unit: m,
                   description: "return altitude above home (the cone may lower it near home)"}
  RTL_DESCEND_ALT: {default: 10.0, type: float, min: 0.0, max: 100.0, unit: m,
                    description: "descend to this above home before landing"}
  RTL_MIN_DIST: {default: 10.0, type: float, min: 0.5, max: 100.0, unit: m,
                 description: "within this of home the cone limits the return altitude"}
  RTL_CONE_ANG: {default: 45, type: int, min: 0, max: 90, unit: deg,
                 description: "half angle of the return cone (0: always RTL_RETURN_ALT)"}
  NAV_ACC_RAD: {default: 2.0, type: float, min: 0.05, max: 200.0, unit: m,
                description: "horizontal acceptance radius of a waypoint (home)"}
  MPC_XY_CRUISE: {default: 5.0, type: float, min: 3.0, max: 20.0, unit: m/s,
                  description: "horizontal speed of autonomous legs (return)"}
  # --- battery (SITL's simulated battery and PX4's estimate, sim/battery.py) and its failsafe
  SIM_BAT_DRAIN: {default: 60.0, type: float, min: 1.0, max: 86400.0, unit: s,
                  description: "armed, the simulated battery drains fully in this time"}
  SIM_BAT_MIN_PCT: {default: 50.0, type: float, min: 0.0, max: 100.0, unit: "%",
                    description: "the simulated battery never drains below this"}
  BAT1_V_EMPTY: {default: 3.6, type: float, min: 2.5, max: 4.5, unit: V, description: "empty cell voltage"}
  BAT1_V_CHARGED: {default: 4.05, type: float, min: 3.0, max: 5.0, unit: V, description: "full cell voltage"}
  BAT1_N_CELLS: {default: 4, type: int, min: 1, max: 16, description: "cells in series (PX4 SITL's rcS: 4)"}
  BAT_LOW_THR: {default: 0.15, type: float, min: 0.12, max: 0.5, description: "low battery warning below this remaining"}
  BAT_CRIT_THR: {default: 0.07, type: float, min: 0.05, max: 0.5, description: "critical battery below this remaining"}
  BAT_EMERGEN_THR: {default: 0.05, type: float, min: 0.03, max: 0.5, description: "emergency battery below this remaining"}
  COM_LOW_BAT_ACT: {default: 0, type: int, min: 0, max: 3,
                    description: "battery failsafe: 0 warn, 1 return, 2 land, 3 return at critical and land at emergency"}
  # --- geofence (navigator geofence.cpp)
  GF_ACTION: {default: 2, type: int, min: 0, max: 5,
              description: "geofence breach: 0 none, 1 warn, 2 hold, 3 return, 4 terminate, 5 land"}
  GF_MAX_HOR_DIST: {default: 0.0, type: float, min: 0.0, max: 10000.0, unit: m,
                    description: "maximum horizontal distance from home (0: off)"}
  GF_MAX_VER_DIST: {default: 0.0, type: float, min: 0.0, max: 10000.0, unit: m,
                    description: "maximum altitude above home (0: off)"}
  COM_RC_OVERRIDE: {default: 1, type: int, min: 0, max: 3,
                    description: "moving sticks switches to position mode: bit 0 in auto modes, bit 1 in offboard"}
  COM_RC_STICK_OV: {default: 30.0, type: float, min: 5.0, max: 80.0, unit: "%/s",
                    description: "stick rate (of full deflection per second) that counts as moving"}
