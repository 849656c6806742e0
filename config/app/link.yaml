# Who the app is on the MAVLink link (offboard/app/link/identity.py). A companion computer shares the
# vehicle's system id and uses an onboard-computer component id, so a ground station (QGC,
# system 255) on the same link through mavlink-router sees a second component of the vehicle,
# not a second ground station. PX4 accepts offboard setpoints and commands from any component.
system_id: 1        # MAVLink system id of the app (the vehicle's; PX4 SITL instance N is N+1)
component_id: 191   # MAV_COMP_ID_ONBOARD_COMPUTER (MAVSDK's own companion type would be 195)
# After each flight the app downloads the flight controller's ULog over MAVLink into the run
# directory (offboard/app/link/fc_log.py), unless that would take longer than this (estimated from
# the log's size and the link: over UDP a 6.7 MB PX4 SITL log took 14 s; over a 921600-baud
# UART about 2.5 min, at 115200 about 20 min). 0: never download.
log_download_max_time: 60.0   # s
