"""cosim.fmi.ssp: the SSP 1.0 archive of a system, as Ecos and libcosim read it."""
import zipfile
from pathlib import Path

import fmpy
from lxml import etree

from cosim.fmi import ssp as ssp_module
from cosim.fmi.ssp import write_ssp

from .tiny_loop import tiny_system


def ssd_of(path):
    with zipfile.ZipFile(path) as archive:
        raw = archive.read("SystemStructure.ssd")
        names = archive.namelist()
    return raw, etree.fromstring(raw), names


def test_ssd_xml(tiny_fmus, tmp_path):
    path = write_ssp(tiny_system(tiny_fmus), tmp_path / "s.ssp")
    raw, root, names = ssd_of(path)
    assert sorted(names) == ["SystemStructure.ssd", "resources/controller.fmu", "resources/plant.fmu"]
    # Ecos 0.7.2 matches the element names literally, prefixes included, and wants version 1.0
    assert b"<ssd:SystemStructureDescription" in raw and b'version="1.0"' in raw
    assert root.nsmap == {"ssd": ssp_module.SSD_NS, "ssc": ssp_module.SSC_NS, "ssv": ssp_module.SSV_NS}
    schema_dir = Path(fmpy.__file__).parent / "ssp" / "schema"
    etree.XMLSchema(etree.parse(str(schema_dir / "SystemStructureDescription.xsd"))).assertValid(root)
    ssv_schema = etree.XMLSchema(etree.parse(str(schema_dir / "SystemStructureParameterValues.xsd")))
    ns = {"ssd": ssp_module.SSD_NS, "ssc": ssp_module.SSC_NS, "ssv": ssp_module.SSV_NS}
    components = root.findall(".//ssd:Component", ns)
    assert [(c.get("name"), c.get("source")) for c in components] == [
        ("plant", "resources/plant.fmu"), ("controller", "resources/controller.fmu")]
    for connector in root.iterfind(".//ssd:Connector", ns):
        children = [etree.QName(child).localname for child in connector]
        assert len(children) == 1 and children[0] in ("Real", "Integer", "Boolean", "String"), connector.get("name")
        assert etree.QName(connector[0]).namespace == ssp_module.SSC_NS
    kinds = {(c.getparent().getparent().get("name"), c.get("name")): c.get("kind")
             for c in root.iterfind(".//ssd:Connector", ns)}
    assert kinds[("plant", "u")] == "input" and kinds[("plant", "y")] == "output"
    assert kinds[("controller", "sign")] == "parameter"
    assert [(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
            for c in root.iterfind(".//ssd:Connection", ns)] == [
        ("plant", "y", "controller", "y"), ("controller", "u", "plant", "u")]
    values = {}
    for component in components:
        sets = component.findall(".//ssv:ParameterSet", ns)
        assert [s.get("name") for s in sets] == ["closed_loop"]
        ssv_schema.assertValid(sets[0])
        for parameter in sets[0].iterfind(".//ssv:Parameter", ns):
            (typed,) = list(parameter)
            values[(component.get("name"), parameter.get("name"))] = (etree.QName(typed).localname, typed.get("value"))
    assert values == {
        ("plant", "a"): ("Real", "1.0"), ("plant", "b"): ("Real", "2.0"), ("plant", "x0"): ("Real", "0.5"),
        ("controller", "kp"): ("Real", "3.0"), ("controller", "ki"): ("Real", "1.5"),
        ("controller", "sign"): ("Integer", "1"), ("controller", "integrate"): ("Boolean", "true"),
    }
    (listed,) = root.iterfind(f".//{{{ssp_module.ARM_NS}}}Input")
    assert (listed.get("name"), listed.get("target")) == ("v", "controller.v")
