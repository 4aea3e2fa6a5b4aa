"""A compliant sphere roller (radius R) at the world origin and rigid hydroelastic boxes
around it, for the tests of what is read from ContactResults (the contact patch, the
compaction probe)."""

from pydrake.geometry import (
    AddCompliantHydroelasticProperties,
    AddRigidHydroelasticProperties,
    Box,
    ProximityProperties,
    Sphere,
)
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, ContactModel
from pydrake.multibody.tree import SpatialInertia

R = 0.025


def add_sphere_and_plates(builder, plates):
    """The finalized continuous plant with the sphere and the boxes of `plates`, each
    (centre, size) or (centre, size, yaw about z); returns (plant, roller geometry ids,
    plate geometry ids, place) where place(plant_context) puts every body at its pose."""
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    plant.set_contact_model(ContactModel.kHydroelasticWithFallback)
    soft = ProximityProperties()
    AddCompliantHydroelasticProperties(
        resolution_hint=0.004, hydroelastic_modulus=2e6, properties=soft
    )
    ball = plant.AddRigidBody("roller", SpatialInertia.SolidSphereWithMass(1.0, R))
    roller = [plant.RegisterCollisionGeometry(ball, RigidTransform(), Sphere(R), "roller", soft)]
    ids, bodies = [], []
    for i, (_, size, *_) in enumerate(plates):
        rigid = ProximityProperties()
        AddRigidHydroelasticProperties(properties=rigid)
        body = plant.AddRigidBody(f"plate{i}", SpatialInertia.SolidBoxWithMass(1.0, *size))
        ids.append(
            plant.RegisterCollisionGeometry(body, RigidTransform(), Box(*size), f"p{i}", rigid)
        )
        bodies.append(body)
    plant.Finalize()

    def place(plant_context):
        plant.SetFreeBodyPose(plant_context, ball, RigidTransform())
        for body, plate in zip(bodies, plates, strict=True):
            yaw = plate[2] if len(plate) > 2 else 0.0
            plant.SetFreeBodyPose(
                plant_context, body, RigidTransform(RollPitchYaw(0, 0, yaw), plate[0])
            )

    return plant, roller, ids, place
