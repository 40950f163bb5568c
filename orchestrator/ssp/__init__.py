"""Read and write systems as SSP 1.0: ``.ssp`` archives and loose ``.ssd`` files.

An SSP archive holds ``SystemStructure.ssd`` at its root and the FMUs under
``resources/``. How a :class:`~orchestrator.system.System` maps onto the SSD:

- each component is an ``ssd:Component`` (``type="application/x-fmu-sharedlibrary"``)
  whose ``source`` is the URI of its FMU, relative to the SSD;
- each scalar connection is an ``ssd:Connection`` from an output to an input;
- each variable a connection or a parameter value refers to, and every numeric output of
  the FMU, is listed as an ``ssd:Connector`` with its kind and type (other tools, fmpy's
  ``simulate_ssp`` among them, record only the signals an SSD declares);
- parameter and start values are an inline ``ssv:ParameterSet`` in the component's
  ``ssd:ParameterBindings``;
- what SSP cannot say (the master algorithm's options) goes into an annotation of type
  ``org.simuun.master`` in the system's ``ssd:Annotations``, and the stop time also into
  ``ssd:DefaultExperiment`` for other tools;
- alternative parameter sets are ``.ssv`` files (``resources/<name>.ssv`` in an archive),
  listed in a second annotation of ours, of type ``org.simuun.parameter-sets``. They are
  not bound, so neither we nor other tools apply them unless asked: the values bound to
  the components are the default, and ``read_system(..., parameter_set="rough")`` applies
  a set on top of them;
- what an application keeps with the system (``System.annotations``, e.g. which
  component is the body) is one annotation per entry, of the entry's type, holding a
  ``simuun:Properties`` element whose attributes are the entry's keys and texts.

Our annotations, in the namespace ``urn:simuun:ssp:master:1`` (the schema allows one
element of any namespace in an ``ssc:Annotation``, hence one annotation each)::

    <ssd:Annotations>
      <ssc:Annotation type="org.simuun.master">
        <simuun:Master stop_time="15.0" step="0.001" predict="body.link[*].fx body.link[*].fy"/>
      </ssc:Annotation>
      <ssc:Annotation type="org.simuun.parameter-sets">
        <simuun:ParameterSets>
          <simuun:ParameterSet name="rough" source="resources/rough.ssv"/>
        </simuun:ParameterSets>
      </ssc:Annotation>
      <ssc:Annotation type="org.example.roles">
        <simuun:Properties body="body" environment="drag"/>
      </ssc:Annotation>
    </ssd:Annotations>

Every master setting is an attribute of ``simuun:Master`` holding its text unchanged
(``MasterSettings.as_dict()`` in, the same dict out), and so is every property; a
``source`` is a URI relative to the SSD. On reading, annotations of other tools are
ignored, and at most 64 application annotations of at most 256 properties each are
accepted.

Archives and SSDs may come from anyone, so they are read through
:mod:`orchestrator.archive`: no member may leave the extraction folder, sizes are
bounded, and XML with a DOCTYPE or entity declarations is refused rather than expanded.
Every fault is an :class:`~orchestrator.errors.SSPError` whose one-line message starts
with the name of the file at fault.

The package is split by job: :mod:`~orchestrator.ssp.write` writes, :mod:`~orchestrator.ssp.read`
reads, and :mod:`~orchestrator.ssp.common` holds the names and checks both share.

Example
-------
>>> write_ssp(system, "swimmer.ssp", {"stop_time": 15.0, "step": 1e-3},      # doctest: +SKIP
...           parameter_sets={"rough": {"drag.lambda_t": 10, "drag.lambda_n": 1}})
>>> list_parameter_sets("swimmer.ssp")                                       # doctest: +SKIP
['rough']
>>> system, settings = read_system("swimmer.ssp", workdir, parameter_set="rough")  # doctest: +SKIP
>>> write_ssv_for(system, {"drag.lambda_n": 20}, "stiff.ssv")                 # doctest: +SKIP
>>> system, settings = read_system("swimmer.ssp", workdir2, parameter_set="stiff.ssv")  # doctest: +SKIP
"""

from .common import NS, SSD_NAME
from .read import extract_ssp, list_parameter_sets, parse_xml, read_ssv, read_system
from .write import write_ssd, write_ssp, write_ssv, write_ssv_for

__all__ = [
    "NS",
    "SSD_NAME",
    "extract_ssp",
    "list_parameter_sets",
    "parse_xml",
    "read_ssv",
    "read_system",
    "write_ssd",
    "write_ssp",
    "write_ssv",
    "write_ssv_for",
]
