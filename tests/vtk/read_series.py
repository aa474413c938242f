"""Independent reader for mmpm's ParaView output: VTK's own XML readers (the
ones ParaView uses) open every file of a .pvd series; prints one JSON object
with what they found, for tests/vtk.rs to check against the run."""
import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader


def read(pvd):
    pvd = Path(pvd)
    root = ET.parse(pvd).getroot()
    assert root.get("type") == "Collection", root.get("type")
    frames = []
    for ds in root.iter("DataSet"):
        path = pvd.parent / ds.get("file")
        r = vtkXMLPolyDataReader()
        r.SetFileName(str(path))
        r.Update()
        if r.GetErrorCode() != 0:
            raise SystemExit(f"{path}: VTK reader error {r.GetErrorCode()}")
        poly = r.GetOutput()
        pd = poly.GetPointData()
        arrays = {}
        for i in range(pd.GetNumberOfArrays()):
            a = pd.GetArray(i)
            v = vtk_to_numpy(a) if a.GetNumberOfTuples() else None
            arrays[a.GetName()] = {
                "components": a.GetNumberOfComponents(),
                "tuples": a.GetNumberOfTuples(),
                "type": a.GetDataTypeAsString(),
                "sum": float(v.astype("float64").sum()) if v is not None else 0.0,
                "max_abs": float(abs(v.astype("float64")).max()) if v is not None else 0.0,
                "first": [float(x) for x in (v[0].ravel() if v is not None else [])],
            }
        pts = vtk_to_numpy(poly.GetPoints().GetData()) if poly.GetNumberOfPoints() else None
        fd = poly.GetFieldData().GetArray("TimeValue")
        frames.append({
            "file": ds.get("file"),
            "timestep": float(ds.get("timestep")),
            "time_value": fd.GetValue(0) if fd is not None else None,
            "points": poly.GetNumberOfPoints(),
            "verts": poly.GetNumberOfVerts(),
            "first_point": [float(x) for x in pts[0]] if pts is not None else [],
            "x_sum": float(pts[:, 0].astype("float64").sum()) if pts is not None else 0.0,
            "arrays": arrays,
        })
    return frames


if __name__ == "__main__":
    print(json.dumps({p: read(p) for p in sys.argv[1:]}))
