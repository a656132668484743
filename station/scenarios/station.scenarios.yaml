# Named scenarios of the simulated station: each key is a scenario name; its value overrides the
# defaults of station.scenario.Scenario (an empty map is the default scenario). A map given here
# (cameras, model_drivers, lcm_buses) replaces the default map. Load with
# station.load_scenario("<name>").

# Hydroelastic contact (compliant hand links and object), SAP, 4 ms, D435 camera, cylinder.
default: {}

# Point contact everywhere (faster, less accurate contact patches).
point_contact:
  plant_config:
    contact_model: point

# No camera (fast simulation for trial-logic tests and the no-rendering benchmark).
no_camera:
  cameras: {}

# A box instead of the cylinder, at a seeded random position and yaw on the table.
random_box:
  object:
    name: box_6x6x12
    random_on_table:
      seed: 7

# A sphere resting on the table at a fixed pose, 1 ms time step.
sphere_fine_step:
  plant_config:
    time_step: 0.001
  object:
    name: sphere_r4
    X_WO:
      translation: [0.55, 0.05, 0.04]
