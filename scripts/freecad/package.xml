<?xml version="1.0" encoding="UTF-8" standalone="no" ?>
<!-- Addon Manager metadata for the TorseFit macro. The Addon Manager reads
     package.xml at the root of a repository, so this folder is published as the root
     of one (see README.md, "Addon Manager"); the files below are relative to it. -->
<package format="1" xmlns="https://wiki.freecad.org/Package_Metadata">
  <name>TorseFit</name>
  <description>Fit exactly developable surfaces to faces, solids or meshes with torse and unfold them: the fitted surface, the flat pattern (faces and a sketch, bend lines included) and the report's figures come back into the document. Sheet-metal parts are developed by their K-factor. Needs the torse program.</description>
  <version>0.2.0</version>
  <date>2026-12-21</date>
  <maintainer email="maintainers@torse.invalid">torse maintainers</maintainer>
  <license>MIT</license>
  <license>Apache-2.0</license>
  <!-- set to the repository (and branch) that publishes this folder as its root -->
  <url type="repository" branch="freecad-addon">https://torse.invalid/torse-freecad</url>
  <url type="readme">https://torse.invalid/torse-freecad/README.md</url>
  <freecadmin>0.20.0</freecadmin>
  <tag>sheet metal</tag>
  <tag>unfold</tag>
  <tag>developable surface</tag>
  <tag>flat pattern</tag>
  <content>
    <macro>
      <name>TorseFit</name>
      <description>Fit developable surfaces to the selection with torse and unfold them</description>
      <file>TorseFit.FCMacro</file>
      <file>torse_freecad.py</file>
      <file>torse_options.py</file>
      <file>torse_dialog.py</file>
    </macro>
  </content>
</package>
