"""Writes the small SOFA files the acoustics tests read, from MIT's KEMAR set (Debian's
libmysofa1 installs it): the first 8 measurements cut to 128 taps, once as they are and once
with a non-finite value planted in each checked field. Needs the netCDF4 package:

    python -m pip install netCDF4
    python systems/src/acoustics/test_data/make_sofa_fixtures.py
"""

import pathlib

import netCDF4
import numpy as np

KEMAR = "/usr/share/libmysofa/MIT_KEMAR_normal_pinna.sofa"
MEASUREMENTS = 8
TAPS = 128
HERE = pathlib.Path(__file__).parent

#: file name: (variable, index into it, value), or None for the valid subset.
FIXTURES = {
    "kemar-subset.sofa": None,
    "nan-impulse-response.sofa": ("Data.IR", (3, 1, 17), np.nan),
    "infinite-delay.sofa": ("Data.Delay", (0, 1), np.inf),
    "nan-source-position.sofa": ("SourcePosition", (5, 2), np.nan),
}


def write(name, planted):
    source = netCDF4.Dataset(KEMAR)
    sizes = {"M": MEASUREMENTS, "N": TAPS}
    with netCDF4.Dataset(HERE / name, "w", format="NETCDF4") as target:
        target.setncatts({key: source.getncattr(key) for key in source.ncattrs()})
        for dimension, value in source.dimensions.items():
            target.createDimension(dimension, sizes.get(dimension, len(value)))
        for variable_name, variable in source.variables.items():
            copied = target.createVariable(
                variable_name, variable.dtype, variable.dimensions, zlib=True, complevel=1
            )
            copied.setncatts({key: variable.getncattr(key) for key in variable.ncattrs()})
            values = variable[tuple(slice(0, sizes.get(d)) for d in variable.dimensions)]
            values = np.array(values)
            if planted is not None and planted[0] == variable_name:
                values[planted[1]] = planted[2]
            copied[...] = values
    source.close()


for name, planted in FIXTURES.items():
    write(name, planted)
    print(HERE / name, (HERE / name).stat().st_size, "bytes")
