# Who the app is on the MAVLink link (offboard/link/identity.py). A companion computer shares the
# vehicle's system id and uses an onboard-computer component id, so a ground station (QGC,
# system 255) on the same link through mavlink-router sees a second component of the vehicle,
# not a second ground station. PX4 accepts offboard setpoints and commands from any component.
system_id: 1        # MAVLink system id of the app (the vehicle's; PX4 SITL instance N is N+1)
component_id: 191   # MAV_COMP_ID_ONBOARD_COMPUTER (MAVSDK's own companion type would be 195)
