"""Every Parquet table of a run, read with this environment's pyarrow and pandas, equals its
CSV copy (columns, rows, and values to the CSV's printed precision)."""
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow
import pyarrow.parquet as pq

out = Path(sys.argv[1])
tables = ["profiles", "stances", "conditions", "subjects", "summary"]
for t in tables:
    arrow = pq.read_table(out / f"{t}.parquet")
    frame = pd.read_parquet(out / f"{t}.parquet")
    csv = pd.read_csv(out / f"{t}.csv", keep_default_na=False, na_values=[""], low_memory=False)
    assert arrow.num_rows == len(csv) == len(frame), (t, arrow.num_rows, len(csv))
    assert list(frame.columns) == list(csv.columns), t
    for c in csv.columns:
        a, b = frame[c], csv[c]
        if pd.api.types.is_numeric_dtype(b) and pd.api.types.is_numeric_dtype(a):
            x, y = a.to_numpy(dtype=float), b.to_numpy(dtype=float)
            assert np.allclose(x, y, rtol=1e-9, atol=0, equal_nan=True), (t, c)
        else:
            # The CSV guards text cells that a spreadsheet would run (a leading apostrophe).
            got = a.fillna("").astype(str).str.lower()
            want = b.fillna("").astype(str).str.lstrip("'").str.lower()
            assert (got == want).all(), (t, c)
print(f"CI: {len(tables)} Parquet tables read by pyarrow {pyarrow.__version__} and pandas {pd.__version__} equal their CSV copies")
