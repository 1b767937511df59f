"""OpenSim 4.6's own MuscleAnalysis of the walking model with its wrapping GeometryPaths, for
tests/opensim_path_tables.rs (pip install opensim==4.6; the tests never run Python).

Usage (from the repository's root):
    python3 tests/data/opensim-walking/export_muscle_analysis.py

Model: datasets/opensim-walking/subject_walk_scaled.osim as it is (Millard muscles on GeometryPaths with
wrap objects, not the function-based paths), mtp joints welded as exampleMocoInverse does
(ModOpReplaceJointsWithWelds). Motion: exactly what MocoInverse prescribes, and what
tests/data/opensim-walking/mocoinverse_coordinates.sto holds (the assembled coordinates): a GCVSplineSet
(degree 5, error variance 0, PositionMotion's spline) over that table, every coordinate's value and
speed set from its spline at each time (the patella's beta included, from its own column).

At every time of the table inside 0.48-1.61 s (1 ms apart, 1131 rows) OpenSim's MuscleAnalysis
(begin, step at every time, end, printResults, as AnalyzeTool drives it) records eight muscles of the right
leg -- one joint: soleus_r, tibant_r (ankle), vasint_r, bfsh_r (knee); the hip's three coordinates:
glmax1_r; two joints: gasmed_r (knee, ankle), recfem_r and semiten_r (hip, knee) -- with moment arms about
the coordinates they cross, the patella's dependent knee_angle_r_beta, and hip_flexion_l, which none of
them crosses (OpenSim writes it as zeros). printResults writes every MuscleAnalysis table; this keeps
walk_MuscleAnalysis_Length.sto and the seven walk_MuscleAnalysis_MomentArm_<coordinate>.sto and deletes
the others. Numbers as MuscleAnalysis prints them (8 decimals).

Then, at every tenth time, it prints for each muscle the largest differences between OpenSim's own
lengthening speed (Muscle::getLengtheningSpeed), -sum_j r_j qdot_j over the free coordinates (r_j from
computeMomentArm), and the time derivative of getLength along the motion (central differences, 1e-6 s):
the measurements quoted in docs/opensim.md. (OpenSim leaves an opensim.log beside the model; delete it.)"""
import glob
import os

import numpy as np
import opensim as osim

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", "..", ".."))
PREFIX = "walk"
MUSCLES = ["soleus_r", "tibant_r", "vasint_r", "bfsh_r", "glmax1_r", "gasmed_r", "recfem_r", "semiten_r"]
COORDINATES = ["hip_flexion_r", "hip_adduction_r", "hip_rotation_r", "knee_angle_r", "knee_angle_r_beta",
               "ankle_angle_r", "hip_flexion_l"]
START, END = 0.48, 1.61

processor = osim.ModelProcessor(os.path.join(ROOT, "datasets/opensim-walking/subject_walk_scaled.osim"))
processor.append(osim.ModOpReplaceJointsWithWelds(["mtp_r", "mtp_l"]))
model = processor.process()

analysis = osim.MuscleAnalysis()
analysis.setName("MuscleAnalysis")
analysis.setMuscles(osim.ArrayStr(MUSCLES[0], 1))
muscles = osim.ArrayStr()
for m in MUSCLES:
    muscles.append(m)
analysis.setMuscles(muscles)
coordinates = osim.ArrayStr()
for c in COORDINATES:
    coordinates.append(c)
analysis.setCoordinates(coordinates)
analysis.setComputeMoments(True)
analysis.setStepInterval(1)
model.addAnalysis(analysis)
state = model.initSystem()

table = osim.TimeSeriesTable(os.path.join(HERE, "mocoinverse_coordinates.sto"))
labels = list(table.getColumnLabels())
splines = osim.GCVSplineSet(table, osim.StdVectorString(labels), 5, 0.0)
spline_of = {labels[i].split("/")[-2]: splines.get(i) for i in range(len(labels))}
coordinate_set = list(model.getCoordinateSet())
times = [t for t in table.getIndependentColumn() if START - 1e-9 <= t <= END + 1e-9]


def set_state(t):
    state.setTime(t)
    tv = osim.Vector(1, t)
    for c in coordinate_set:
        f = spline_of[c.getName()]
        c.setValue(state, f.calcValue(tv), False)
        c.setSpeedValue(state, f.calcDerivative(osim.StdVectorInt([0]), tv))
    model.realizeVelocity(state)


set_state(times[0])
analysis.begin(state)
for i, t in enumerate(times):
    set_state(t)
    analysis.step(state, i)
analysis.end(state)
analysis.printResults(PREFIX, HERE)
keep = {os.path.join(HERE, PREFIX + "_MuscleAnalysis_Length.sto")}
keep |= {os.path.join(HERE, PREFIX + "_MuscleAnalysis_MomentArm_" + c + ".sto") for c in COORDINATES}
for f in glob.glob(os.path.join(HERE, PREFIX + "_MuscleAnalysis_*.sto")):
    if f not in keep:
        os.remove(f)
print(len(times), "times,", len(MUSCLES), "muscles,", len(COORDINATES), "moment-arm coordinates;",
      "kept", sorted(os.path.basename(f) for f in keep))

# OpenSim's lengthening speed against -sum r qdot and against d/dt of its length.
free = [c for c in coordinate_set if not c.isConstrained(state)]
step = 1e-6
for name in MUSCLES:
    muscle = model.getMuscles().get(name)
    worst_arms = worst_derivative = 0.0
    for t in times[::10]:
        set_state(t)
        speed = muscle.getLengtheningSpeed(state)
        from_arms = -sum(muscle.computeMomentArm(state, c) * c.getSpeedValue(state) for c in free)
        set_state(t + step)
        after = muscle.getLength(state)
        set_state(t - step)
        before = muscle.getLength(state)
        worst_arms = max(worst_arms, abs(speed - from_arms))
        worst_derivative = max(worst_derivative, abs(speed - (after - before) / (2 * step)))
    print("%-10s |getLengtheningSpeed + sum r qdot| <= %.1e m/s, |getLengtheningSpeed - dl/dt| <= %.1e m/s"
          % (name, worst_arms, worst_derivative))
