"""The simulated surgical workcell: MuJoCo model runtime, Phantom inputs, sensors, recordings."""
