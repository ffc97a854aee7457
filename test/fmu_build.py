"""
Build the test FMUs of ``test/fmus/`` into ``.fmu`` files with gcc.

:func:`build_all` compiles the tank's C source against the FMI 2.0 headers
that ship with fmpy and packs one FMU per variant (see ``VARIANTS``): the
tank as Model Exchange and as Co-Simulation, with a stop time, and the bad
FMUs a user may meet.  It takes about a second.
"""

import os
import pathlib
import shutil
import subprocess
import zipfile

import fmpy

SOURCES = pathlib.Path(__file__).resolve().parent / 'fmus'
GUID = '{8c4e810f-3df3-4a00-8276-176fa3c9f001}'
ME = '<ModelExchange modelIdentifier="tank" providesDirectionalDerivative="{dd}"/>'
CS = '<CoSimulation modelIdentifier="tank" canHandleVariableCommunicationStepSize="true"/>'
ME3 = '<ModelExchange modelIdentifier="tank" providesDirectionalDerivatives="true"/>'

#: Fields of ``tank.xml`` that every variant starts from.
BASE = {'GUID': GUID, 'EVENT_INDICATORS': '0', 'INTERFACES': ME.format(dd='true'),
        'DEFAULT_EXPERIMENT': '<DefaultExperiment startTime="0"/>',
        'LEVEL': 'level', 'INFLOW': 'inflow', 'AREA': 'area', 'INFLOW_TYPE': 'Real',
        'INFLOW_VARIABILITY': 'continuous', 'INFLOW_ATTRIBUTES': 'unit="m3/s" min="0"'}

#: Variant name -> (binary, fields that differ from BASE); the ``fmi3`` binary
#: goes with the FMI 3.0 description ``tank3.xml``.
VARIANTS = {
    'tank_me': ('plain', {}),
    'tank_me_fd': ('plain', {'INTERFACES': ME.format(dd='false')}),
    'tank_me_stop': ('plain', {'DEFAULT_EXPERIMENT':
                               '<DefaultExperiment startTime="0" stopTime="0.5"/>'}),
    'tank_cs': ('plain', {'INTERFACES': CS}),
    'tank_cs_stop': ('plain', {'INTERFACES': CS, 'DEFAULT_EXPERIMENT':
                               '<DefaultExperiment startTime="0" stopTime="0.5"/>'}),
    'dotted': ('plain', {'LEVEL': 'tank.level', 'INFLOW': 'tank.in flow[1]'}),
    'collision': ('plain', {'INFLOW': 'outflow_'}),
    'setting_name': ('plain', {'AREA': 'step.size'}),
    'integer_input': ('plain', {'INFLOW_TYPE': 'Integer', 'INFLOW_ATTRIBUTES': 'min="0"',
                                'INFLOW_VARIABILITY': 'discrete'}),
    'event_indicator': ('plain', {'EVENT_INDICATORS': '1'}),
    'time_event': ('time_event', {}),
    'step_event': ('step_event', {}),
    'wrong_guid': ('plain', {'GUID': '{00000000-0000-0000-0000-000000000000}'}),
    'no_binary': (None, {}),
    'tank3_me': ('fmi3', {'INTERFACES': ME3}),
    'tank3_cs': ('fmi3', {'INTERFACES': CS}),
    'clock_start2': ('clock', {'DEFAULT_EXPERIMENT': '<DefaultExperiment startTime="2"/>'}),
    'clock_start2_cs': ('clock', {'INTERFACES': CS, 'DEFAULT_EXPERIMENT':
                                  '<DefaultExperiment startTime="2"/>'}),
}

#: Sources and extra compiler flags of each binary.
BINARIES = {'plain': (['tank.c'], []), 'time_event': (['tank.c'], ['-DNEXT_EVENT_TIME=1.0']),
            'step_event': (['tank.c'], ['-DSTEP_EVENT_LEVEL=1.25']),
            'clock': (['tank.c'], ['-DSPILL_IS_TIME']),
            'fmi3': (['tank3.c', 'tank3_stubs.c'], [])}


def model_description(template='tank.xml', **fields):
    """Return ``template`` with its ``@FIELD@`` placeholders filled in."""
    text = (SOURCES / template).read_text(encoding='utf-8')
    for key, value in {**BASE, **fields}.items():
        text = text.replace(f'@{key}@', value)
    return text


def compile_binary(out, sources, flags=()):
    """Compile ``sources`` of ``test/fmus/`` into the shared library ``out``."""
    include = os.path.join(os.path.dirname(fmpy.__file__), 'c-code')
    subprocess.run(['gcc', '-shared', '-fPIC', '-O2', '-ffp-contract=off', '-Wall',
                    '-Werror', '-I', include, *flags, '-o', str(out),
                    *(str(SOURCES / name) for name in sources), '-lm'], check=True)


def build_all(directory):
    """
    Build every variant into ``directory``; return ``{variant: path}``.

    Also ``not_a_zip`` (a text file named ``.fmu``) and ``missing`` (a path
    with no file).
    """
    directory = pathlib.Path(directory)
    libs = {}
    for name, (sources, flags) in BINARIES.items():
        libs[name] = directory / f'{name}.so'
        compile_binary(libs[name], sources, flags)
    paths = {}
    for variant, (binary, fields) in VARIANTS.items():
        path = directory / f'{variant}.fmu'
        fmi3 = binary == 'fmi3'
        with zipfile.ZipFile(path, 'w') as fmu:
            fmu.writestr('modelDescription.xml', model_description(
                'tank3.xml' if fmi3 else 'tank.xml', **fields))
            if binary is not None:
                # FMI 3.0 names the platform <arch>-<os>, FMI 2.0 linux64 and the like.
                folder = fmpy.platform_tuple if fmi3 else fmpy.platform
                fmu.write(libs[binary], f'binaries/{folder}/tank.so')
            for name in BINARIES[binary or 'plain'][0] + ['tank_equations.h']:
                fmu.write(SOURCES / name, f'sources/{name}')
        paths[variant] = str(path)
    paths['not_a_zip'] = str(directory / 'not_a_zip.fmu')
    pathlib.Path(paths['not_a_zip']).write_text('not an FMU\n', encoding='utf-8')
    paths['missing'] = str(directory / 'missing.fmu')
    return paths


if __name__ == '__main__':
    import sys
    target = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else 'fmus_built')
    shutil.rmtree(target, ignore_errors=True)
    target.mkdir(parents=True)
    for key, value in build_all(target).items():
        print(key, value)
