"""schemas layer of grasp-society."""
