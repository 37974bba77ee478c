"""armrobot.controllers."""
