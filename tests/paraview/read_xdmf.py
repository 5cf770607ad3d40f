# Reads a result.xdmf with ParaView's XDMF readers and prints, per reader, the
# time steps and, at the first and last one, each block's points, cells, bounds
# and point arrays with their ranges. A manual check (ParaView is not a
# dependency of the project, and this script is not run by ctest):
#
#   apt-get install --no-install-recommends paraview python3-paraview
#   QT_QPA_PLATFORM=offscreen pvpython --force-offscreen-rendering \
#       tests/paraview/read_xdmf.py DIR/result.xdmf [Xdmf3ReaderS,Xdmf3ReaderT,XDMFReader]
import sys

from paraview import servermanager
from paraview.simple import Delete, XDMFReader, Xdmf3ReaderS, Xdmf3ReaderT

path = sys.argv[1]
names = sys.argv[2].split(",") if len(sys.argv) > 2 else ["Xdmf3ReaderS", "Xdmf3ReaderT", "XDMFReader"]
makers = {
    "Xdmf3ReaderS": lambda: Xdmf3ReaderS(FileName=[path]),
    "Xdmf3ReaderT": lambda: Xdmf3ReaderT(FileName=[path]),
    "XDMFReader": lambda: XDMFReader(FileNames=[path]),
}


def blocks(data):
    if not data.IsA("vtkCompositeDataSet"):
        return [("-", data)]
    out, it = [], data.NewIterator()
    it.InitTraversal()
    while not it.IsDoneWithTraversal():
        meta = it.GetCurrentMetaData()
        out.append((meta.Get(data.NAME()) if meta.Has(data.NAME()) else "-", it.GetCurrentDataObject()))
        it.GoToNextItem()
    return out


for name in names:
    print("=== reader", name)
    reader = makers[name]()
    reader.UpdatePipelineInformation()
    tv = reader.TimestepValues
    times = [tv] if isinstance(tv, float) else list(tv)
    print("  time steps: %d, from %.9g to %.9g s" % (len(times), times[0], times[-1]))
    for t in sorted({times[0], times[-1]}):
        reader.UpdatePipeline(t)
        data = servermanager.Fetch(reader)
        print("  t = %.9g s: %d points, %d cells" % (t, data.GetNumberOfPoints(), data.GetNumberOfCells()))
        for block_name, b in blocks(data):
            pd = b.GetPointData()
            arrays = []
            for i in range(pd.GetNumberOfArrays()):
                a = pd.GetArray(i)
                if a.GetNumberOfComponents() == 1:
                    arrays.append("%s %s [%g, %g]" % ((a.GetName(), a.GetDataTypeAsString()) + a.GetRange()))
                else:
                    arrays.append("%s %s x%d |max| %g" % (a.GetName(), a.GetDataTypeAsString(),
                                                          a.GetNumberOfComponents(), a.GetMaxNorm()))
            print("    block %s: %d points, %d cells, bounds %s" %
                  (block_name, b.GetNumberOfPoints(), b.GetNumberOfCells(),
                   " ".join("%.4g" % x for x in b.GetBounds())))
            print("      " + "; ".join(arrays))
    Delete(reader)
