"""The JawDemo model options shared by the model-option and contact tests."""
from __future__ import annotations

from jaw_sim.model import ModelConfig

#: JawDemo (artisynth_models dynjaw): planar 40 deg bilateral TMJs, one-sided posterior walls,
#: bite planes and lateral walls (no clearance), jaw damping 10 N s/m and 1e-4 N m s/rad.
JAW_DEMO = ModelConfig(variant='intact', tmj_surface='planar', posterior_wall='unilateral',
                       bite_planes=('RBITE', 'LBITE'), bite_planes_unilateral=True, lateral_walls=('RLTRL', 'LLTRL'),
                       frame_damping_Ns_per_m=10.0, frame_damping_Nms_per_rad=1e-4, muscle_damping_Ns_per_m=0.0,
                       contact_compliance_per_kg=1e-6)
