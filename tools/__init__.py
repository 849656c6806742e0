"""Tools around the vehicle link, for tests and campaigns, never in a flight: the link fault
proxy (linkfault), hostile wire input (wire_hostile), a baud-limited serial line
(serial_bridge), a simulated safety pilot (pilot), the PX4 conformance check (conformance) and
the host's timing floor (jitter)."""
