"""Pure mappers between wire types (schemas) and domain objects (robot_models, solvers), one
module per resource: geometry (poses, objects), analysis, plan, commands. They copy fields
and convert arrays; they load no model and do no planner work (service.planning does)."""
