"""The geometry of exampleMocoInverse on MocoInverse's own time grid, from the PositionMotion that
MocoInverse itself builds (OpenSim 4.6, pip install opensim==4.6; no solve).

export_from_opensim.py refits a second PositionMotion to the table initializeKinematics() returns
(re-assembled, re-splined): its q differ from MocoInverse's by up to 3.4e-9 rad, but its
accelerations by up to 6e-3 rad/s^2 (1 ms knots), so its generalized forces differ from the ones
MocoInverse's implicit residual uses by up to 0.13 N (pelvis_tx), enough to move the optimum by
7e-6 relative. This script takes the functions of the 'position_motion' component of the model
MocoInverse.initialize() poses instead; everything else is computed as export_from_opensim.py
does (same processed model, getLength / getLengtheningSpeed / computeMomentArm, the
InverseDynamicsSolver with every actuator switched off, the patella's beta force folded into the
knee through the coupler).
Usage: python export_mocoinverse_grid.py DATA_DIR SOLUTION.sto OUT_DIR
DATA_DIR as for mocoinverse_walking.py (a writable copy: OpenSim writes opensim.log there); writes OUT_DIR/opensim_{kinematics,muscles,generalized_forces}_grid.csv
at the .sto's times."""
import csv, os, sys
import numpy as np
import opensim as osim

data, sto, outdir = (os.path.abspath(a) for a in sys.argv[1:4])
os.chdir(data)


def processed_model():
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
study = inv.initialize()
rep = study.getProblem().createRep()
pm = osim.PositionMotion.safeDownCast(rep.getModelBase().getComponent("position_motion"))
funcs = pm.get_functions()
fn = {funcs.get(i).getName(): funcs.get(i) for i in range(funcs.getSize())}

model = processed_model().process()
state = model.initSystem()
coords = list(model.getCoordinateSet())
free = [c for c in coords if not c.isConstrained(state)]
coupled = {}
for i in range(model.getConstraintSet().getSize()):
    cc = osim.CoordinateCouplerConstraint.safeDownCast(model.getConstraintSet().get(i))
    if cc is not None:
        lf = osim.LinearFunction.safeDownCast(cc.getFunction())
        coupled[cc.getDependentCoordinateName()] = (cc.getIndependentCoordinateNames().get(0), lf.getSlope())


def func(c):
    for key in (c.getAbsolutePathString(), c.getName()):
        if key in fn:
            return fn[key]
    raise KeyError(c.getAbsolutePathString())


uindex = {}
for c in coords:
    state.setU(osim.Vector(state.getNU(), 0.0))
    c.setSpeedValue(state, 1.0)
    u = state.getU()
    uindex[c.getName()] = [i for i in range(u.size()) if u.get(i) == 1.0][0]
muscles = [model.getMuscles().get(i) for i in range(model.getMuscles().getSize())]
acts = [model.getActuators().get(i) for i in range(model.getActuators().getSize())]
ids = osim.InverseDynamicsSolver(model)
times = np.array(osim.TimeSeriesTable(sto).getIndependentColumn())
os.makedirs(outdir, exist_ok=True)
fk = open(os.path.join(outdir, "opensim_kinematics_grid.csv"), "w", newline=""); kw = csv.writer(fk)
kw.writerow(["time"] + sum([[c.getName() + "/value", c.getName() + "/speed", c.getName() + "/acceleration"] for c in coords], []))
fm = open(os.path.join(outdir, "opensim_muscles_grid.csv"), "w", newline=""); mw = csv.writer(fm)
mw.writerow(["time", "muscle", "length", "lengthening_speed"] + ["moment_arm_" + c.getName() for c in free])
fo = open(os.path.join(outdir, "opensim_generalized_forces_grid.csv"), "w", newline=""); ow = csv.writer(fo)
ow.writerow(["time"] + [c.getName() for c in free])
for t in times:
    t = float(t)
    state.setTime(t)
    tv = osim.Vector(1, t)
    udot = osim.Vector(state.getNU(), 0.0)
    for c in coords:
        f = func(c)
        c.setValue(state, f.calcValue(tv), False)
        c.setSpeedValue(state, f.calcDerivative(osim.StdVectorInt([0]), tv))
        udot.set(uindex[c.getName()], f.calcDerivative(osim.StdVectorInt([0, 0]), tv))
    for a in acts:
        a.setAppliesForce(state, False)
    model.realizeDynamics(state)
    kw.writerow([t] + sum([[c.getValue(state), c.getSpeedValue(state), udot.get(uindex[c.getName()])] for c in coords], []))
    for m in muscles:
        mw.writerow([t, m.getName(), m.getLength(state), m.getLengtheningSpeed(state)] + [m.computeMomentArm(state, c) for c in free])
    tau = ids.solve(state, udot)
    g = {c.getName(): tau.get(uindex[c.getName()]) for c in coords}
    for dep, (ind, slope) in coupled.items():
        g[ind] += slope * g[dep]
    ow.writerow([t] + [g[c.getName()] for c in free])
for f in (fk, fm, fo):
    f.close()
print(len(times), "times;", len(coords), "coordinates,", len(free), "free;", len(muscles), "muscles")
