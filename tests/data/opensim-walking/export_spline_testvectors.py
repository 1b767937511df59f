"""Test vectors for musco's reading of coordinates (tests/opensim_motion.rs), from OpenSim 4.6 itself
(pip install opensim==4.6); the tests never run Python.

Usage: python export_spline_testvectors.py EXAMPLE_DIR
  EXAMPLE_DIR: OpenSim's example3DWalking folder (subject_walk_scaled.osim, its FunctionBasedPathSet, grf_walk.*);
  coordinates.sto is read from this script's folder (the repository's copy).

Writes, beside this script:
  opensim_gcvspline.csv: OpenSim's GCVSplineSet(table, labels, degree 5, error variance 0) over coordinates.sto as
      it is (no assembly), evaluated with calcValue / calcDerivative([0]) / calcDerivative([0, 0]) at times between
      and on the knots (0.48 + 0.0047 k s);
  mocoinverse_coordinates.sto: the coordinates that the PositionMotion of export_from_opensim.py (and so
      opensim_kinematics.csv) is fitted to: MocoInverse's kinematics, assembled by
      StatesTrajectory.createFromStatesTable(model, kin, True, True, True), exported at every time of
      coordinates.sto, 17 significant digits."""
import os, sys
import numpy as np
import opensim as osim

HERE = os.path.dirname(os.path.abspath(__file__))
EXAMPLE = sys.argv[1]

table = osim.TimeSeriesTable(os.path.join(HERE, "coordinates.sto"))
labels = list(table.getColumnLabels())
splines = osim.GCVSplineSet(table, osim.StdVectorString(labels), 5, 0.0)
times = np.round(np.arange(0.48, 1.61 + 1e-9, 0.0047), 10)
with open(os.path.join(HERE, "opensim_gcvspline.csv"), "w") as f:
    names = [l.split("/")[-2] for l in labels]
    f.write(",".join(["time"] + sum([[n + "/value", n + "/speed", n + "/acceleration"] for n in names], [])) + "\n")
    for t in times:
        tv = osim.Vector(1, float(t))
        row = [repr(float(t))]
        for i in range(len(labels)):
            s = splines.get(i)
            row += [repr(s.calcValue(tv)), repr(s.calcDerivative(osim.StdVectorInt([0]), tv)),
                    repr(s.calcDerivative(osim.StdVectorInt([0, 0]), tv))]
        f.write(",".join(row) + "\n")


def processed_model():
    """As export_from_opensim.py (exampleMocoInverse's model processor)."""
    mp = osim.ModelProcessor(os.path.join(EXAMPLE, "subject_walk_scaled.osim"))
    mp.append(osim.ModOpAddExternalLoads(os.path.join(EXAMPLE, "grf_walk.xml")))
    mp.append(osim.ModOpReplaceJointsWithWelds(["mtp_r", "mtp_l"]))
    mp.append(osim.ModOpAddResiduals(250.0, 50.0, 1.0))
    mp.append(osim.ModOpIgnoreTendonCompliance())
    mp.append(osim.ModOpReplaceMusclesWithDeGrooteFregly2016())
    mp.append(osim.ModOpIgnorePassiveFiberForcesDGF())
    mp.append(osim.ModOpScaleActiveFiberForceCurveWidthDGF(1.5))
    mp.append(osim.ModOpReplacePathsWithFunctionBasedPaths(
        os.path.join(EXAMPLE, "subject_walk_scaled_FunctionBasedPathSet.xml")))
    mp.append(osim.ModOpAddReserves(1.0))
    return mp


model = processed_model().process()
model.initSystem()
inv = osim.MocoInverse()
inv.setModel(processed_model())
inv.setKinematics(osim.TableProcessor(os.path.join(HERE, "coordinates.sto")))
inv.set_kinematics_allow_extra_columns(True)
kin = inv.initializeKinematics()
if not kin.hasTableMetaDataKey("inDegrees"):
    kin.addTableMetaDataString("inDegrees", "no")
traj = osim.StatesTrajectory.createFromStatesTable(model, kin, True, True, True)
names = [c.getAbsolutePathString() + "/value" for c in model.getCoordinateSet()]
assembled = traj.exportToTable(model, osim.StdVectorString(names))
t = assembled.getIndependentColumn()
with open(os.path.join(HERE, "mocoinverse_coordinates.sto"), "w") as f:
    f.write("mocoinverse_coordinates\ninDegrees=no\nDataType=double\nversion=3\nendheader\n")
    f.write("\t".join(["time"] + list(assembled.getColumnLabels())) + "\n")
    for i in range(assembled.getNumRows()):
        row = assembled.getRowAtIndex(i)
        f.write("\t".join([repr(t[i])] + ["%.17g" % row[j] for j in range(row.size())]) + "\n")
print(len(times), "spline times;", assembled.getNumRows(), "assembled rows,", assembled.getNumColumns(), "columns")
