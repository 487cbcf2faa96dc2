"""Small builders the simulation tests share."""

from planning.simulation.bodies import lumped_bodies
from planning.simulation.hydraulics import HydraulicParameters, cylinder_hydraulics
from planning.simulation.linkage_table import linkage_table
from planning.simulation.multibody import build_model
from planning.simulation.plant import build_plant


def make_plant(machine, payload_kg=0.0, soil=None, friction=True, **overrides):
    """(plant, nominal model, parameters, cylinders) as ``simulate`` builds them."""
    nominal = build_model(machine)
    model = build_model(machine, lumped_bodies(machine, payload_kg)) if payload_kg else nominal
    params = HydraulicParameters.from_machine(machine, **overrides)
    cylinders = cylinder_hydraulics(machine, params, nominal)
    plant = build_plant(machine, model, linkage_table(machine), params, cylinders, soil,
                        machine.extras.get("bucket_width_m", 0.0), friction)
    return plant, nominal, params, cylinders
