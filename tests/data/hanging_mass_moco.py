"""The bundled hanging-mass problems (problems/hanging-mass.toml, hanging-mass-compliant.toml) in
OpenSim Moco 4.6 itself (pip install opensim==4.6): Moco's exampleHangingMuscle model with no
pennation, fixed final time 0.5 s, x from 0.15 m to 0.13 m at rest, Hermite-Simpson with 50
intervals, MocoControlGoal (integral of e^2), tolerance 1e-9; the start at rest at the static
equilibrium: the activation given on the command line (the CasADi scripts compute it), and for
the elastic tendon f_T(0) = m*g/F_max.
Usage: python hanging_mass_moco.py                       (rigid tendon, a0 = 0.14527117617992852)
       python hanging_mass_moco.py compliant 0.1478281599421613"""
import opensim as osim, sys, math
compliant = len(sys.argv) > 1
a0 = float(sys.argv[2]) if len(sys.argv) > 2 else 0.14527117617992852
model = osim.Model(); model.setName("hanging_muscle")
model.set_gravity(osim.Vec3(9.81, 0, 0))
body = osim.Body("body", 0.5, osim.Vec3(0), osim.Inertia(1)); model.addComponent(body)
joint = osim.SliderJoint("joint", model.getGround(), body)
joint.updCoordinate().setName("height"); model.addComponent(joint)
m = osim.DeGrooteFregly2016Muscle(); m.setName("muscle")
m.set_max_isometric_force(30.0); m.set_optimal_fiber_length(0.10); m.set_tendon_slack_length(0.05)
m.set_tendon_strain_at_one_norm_force(0.10); m.set_ignore_tendon_compliance(not compliant)
m.set_fiber_damping(0.01); m.set_tendon_compliance_dynamics_mode("implicit")
m.set_max_contraction_velocity(10); m.set_pennation_angle_at_optimal(0.0)
m.addNewPathPoint("origin", model.updGround(), osim.Vec3(0)); m.addNewPathPoint("insertion", body, osim.Vec3(0))
model.addForce(m); model.finalizeConnections()
study = osim.MocoStudy(); p = study.updProblem(); p.setModelAsCopy(model)
p.setTimeBounds(0, 0.5)
p.setStateInfo("/joint/height/value", [0.10, 0.20], 0.15, 0.13)
p.setStateInfo("/joint/height/speed", [-1, 1], 0, 0)
p.setStateInfo("/forceset/muscle/activation", [0, 1], a0)
if compliant:
    p.setStateInfo("/forceset/muscle/normalized_tendon_force", [0, 5], 0.5 * 9.81 / 30.0)
p.setControlInfo("/forceset/muscle", [0, 1])
p.addGoal(osim.MocoControlGoal("effort"))
s = study.initCasADiSolver(); s.set_num_mesh_intervals(50); s.set_transcription_scheme("hermite-simpson")
s.set_optim_convergence_tolerance(1e-9); s.set_optim_constraint_tolerance(1e-9)
s.set_multibody_dynamics_mode("explicit")
sol = study.solve()
print("J", repr(sol.getObjective()), sol.getStatus(), sol.getNumIterations())
