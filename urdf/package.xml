<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!--
  Package manifest so that URIs of the form package://manipulator_diagrams/<file>
  resolve to this folder (installed as the Python package diagrams.urdf).
  With pydrake:  parser.package_map().PopulateFromFolder(str(folder))
            or:  parser.package_map().Add("manipulator_diagrams", str(folder))
-->
<package format="3">
  <name>manipulator_diagrams</name>
  <version>0.1.0</version>
  <description>
    Robot descriptions (PUMA 560 with the Armstrong-Khatib-Burdick parameters,
    planar two-link and four-link arms) used by manipulator-diagrams.
  </description>
  <maintainer email="maintainers@example.invalid">manipulator-diagrams maintainers</maintainer>
  <license>BSD-3-Clause</license>
  <export>
  </export>
</package>
