"""The flying app: what runs on the companion computer during a flight. flight.fly() is one
flight (preflight, arming or the pilot's start, the control loop in runtime.py, landing, logs);
link/ talks MAVLink through MAVSDK; safety.py and authority.py decide when the app stops and who
is in charge; output.py turns a controller's command into the setpoint PX4 follows."""
