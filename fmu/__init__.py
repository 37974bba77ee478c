"""armrobot.fmu."""
