"""service layer of grasp-society."""
