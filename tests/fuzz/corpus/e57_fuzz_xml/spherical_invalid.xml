<?xml version="1.0" encoding="UTF-8"?>
<e57Root type="Structure" xmlns="http://www.astm.org/COMMIT/E57/2010-e57-v1.0" xmlns:nor="http://www.libe57.org/E57_NOR_surface_normals.txt">
  <formatName type="String"><![CDATA[ASTM E57 3D Imaging Data File]]></formatName>
  <guid type="String"><![CDATA[{846B36AC-9D0D-B8DC-96AF-F2433E2824C0}]]></guid>
  <versionMajor type="Integer">1</versionMajor>
  <versionMinor type="Integer">0</versionMinor>
  <e57LibraryVersion type="String"><![CDATA[pointwall]]></e57LibraryVersion>
  <coordinateMetadata type="String"/>
  <data3D type="Vector" allowHeterogeneousChildren="1">
    <vectorChild type="Structure">
      <guid type="String"><![CDATA[{1196FADA-0427-1252-14AE-0BFECD18B5C4}]]></guid>
      <name type="String">sph</name>
      <pose type="Structure">
        <rotation type="Structure"><w type="Float">1</w><x type="Float">0</x><y type="Float">0</y><z type="Float">0</z></rotation>
        <translation type="Structure"><x type="Float">0</x><y type="Float">0</y><z type="Float">0</z></translation>
      </pose>
      <intensityLimits type="Structure"><intensityMinimum type="Integer">0</intensityMinimum><intensityMaximum type="Integer">65535</intensityMaximum></intensityLimits>
      <cartesianBounds type="Structure"><xMinimum type="Float">-1.2104848556363657</xMinimum><xMaximum type="Float">2.2</xMaximum><yMinimum type="Float">-1.317229021021086</yMinimum><yMaximum type="Float">2.3051507867868994</yMaximum><zMinimum type="Float">-1.0183249825157283</zMinimum><zMaximum type="Float">2.428313419845199</zMaximum></cartesianBounds>
      <points type="CompressedVector" fileOffset="48" recordCount="24">
        <prototype type="Structure">
          <sphericalRange type="Float" precision="double"/>
          <sphericalAzimuth type="Float" precision="double"/>
          <sphericalElevation type="Float" precision="double"/>
          <sphericalInvalidState type="Integer" minimum="0" maximum="2"/>
          <intensity type="Integer" minimum="0" maximum="65535"/>
        </prototype>
        <codecs type="Vector" allowHeterogeneousChildren="1"/>
      </points>
    </vectorChild>
  </data3D>
  <images2D type="Vector" allowHeterogeneousChildren="1"/>
</e57Root>
