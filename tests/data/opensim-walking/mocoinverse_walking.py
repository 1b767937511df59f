"""OpenSim's exampleMocoInverse (3-D walking, 80 muscles) run by OpenSim Moco 4.6 itself
(pip install opensim==4.6), with the model prepared exactly as export_from_opensim.py's
processed_model() does (the ModelProcessor of exampleMocoInverse), kinematics from coordinates.sto
(TableProcessor, extra columns allowed), 0.48-1.61 s, mesh interval 0.02 s, MocoInverse's own
formulation (MocoControlGoal over all controls, MocoInitialActivationGoal, CasADi solver,
Hermite-Simpson, free midpoint controls), convergence and constraint tolerance TOL (default 1e-6).
Writes the MocoSolution (.sto, its time column is the 115-point Hermite-Simpson grid) and prints
objective, IPOPT status, iterations and wall time as '# key = value' lines.
Usage: python mocoinverse_walking.py DATA_DIR [TOL [OUT.sto]]
DATA_DIR holds subject_walk_scaled.osim, subject_walk_scaled_FunctionBasedPathSet.xml,
coordinates.sto, grf_walk.xml, grf_walk.mot: a writable copy of shared/opensim/example3DWalking, since
OpenSim writes opensim.log and a delete_this_to_stop_optimization_*.txt file into its working directory."""
import os, sys, time
import opensim as osim

data = os.path.abspath(sys.argv[1])
tol = float(sys.argv[2]) if len(sys.argv) > 2 else 1e-6
out = os.path.abspath(sys.argv[3] if len(sys.argv) > 3 else "mocoinverse_solution.sto")  # before the chdir
os.chdir(data)  # grf_walk.xml names grf_walk.mot relative to the working directory


def processed_model():
    """The model exactly as OpenSim's exampleMocoInverse (3-D walking) prepares it."""
    mp = osim.ModelProcessor(os.path.join(data, "subject_walk_scaled.osim"))
    mp.append(osim.ModOpAddExternalLoads(os.path.join(data, "grf_walk.xml")))
    mp.append(osim.ModOpReplaceJointsWithWelds(["mtp_r", "mtp_l"]))
    mp.append(osim.ModOpAddResiduals(250.0, 50.0, 1.0))
    mp.append(osim.ModOpIgnoreTendonCompliance())
    mp.append(osim.ModOpReplaceMusclesWithDeGrooteFregly2016())
    mp.append(osim.ModOpIgnorePassiveFiberForcesDGF())
    mp.append(osim.ModOpScaleActiveFiberForceCurveWidthDGF(1.5))
    mp.append(osim.ModOpReplacePathsWithFunctionBasedPaths(
        os.path.join(data, "subject_walk_scaled_FunctionBasedPathSet.xml")))
    mp.append(osim.ModOpAddReserves(1.0))
    return mp


inv = osim.MocoInverse()
inv.setModel(processed_model())
inv.setKinematics(osim.TableProcessor(os.path.join(data, "coordinates.sto")))
inv.set_initial_time(0.48)
inv.set_final_time(1.61)
inv.set_mesh_interval(0.02)
inv.set_kinematics_allow_extra_columns(True)
inv.set_convergence_tolerance(tol)
inv.set_constraint_tolerance(tol)
t0 = time.time()
res = inv.solve()  # keep the MocoInverseSolution alive: getMocoSolution() returns a reference into it
wall = time.time() - t0
sol = res.getMocoSolution()
sol.write(out)
print(f"# opensim = {osim.__version__}")
print(f"# tolerance = {tol!r}")
print(f"# objective = {sol.getObjective()!r}")
print(f"# status = {sol.getStatus()}")
print(f"# iterations = {sol.getNumIterations()}")
print(f"# solver_duration_s = {sol.getSolverDuration():.1f}")
print(f"# wall_time_s = {wall:.1f}")
print(f"# grid_points = {sol.getNumTimes()}")
