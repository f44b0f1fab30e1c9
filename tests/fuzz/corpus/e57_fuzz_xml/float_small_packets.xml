<?xml version="1.0" encoding="UTF-8"?>
<e57Root type="Structure" xmlns="http://www.astm.org/COMMIT/E57/2010-e57-v1.0" xmlns:nor="http://www.libe57.org/E57_NOR_surface_normals.txt">
  <formatName type="String"><![CDATA[ASTM E57 3D Imaging Data File]]></formatName>
  <guid type="String"><![CDATA[{65149D0A-8E60-2809-4C63-FD64D592F946}]]></guid>
  <versionMajor type="Integer">1</versionMajor>
  <versionMinor type="Integer">0</versionMinor>
  <e57LibraryVersion type="String"><![CDATA[pointwall]]></e57LibraryVersion>
  <coordinateMetadata type="String"/>
  <data3D type="Vector" allowHeterogeneousChildren="1">
    <vectorChild type="Structure">
      <guid type="String"><![CDATA[{5D79937B-5F47-4351-C88E-443BC230F387}]]></guid>
      <name type="String">c</name>
      <pose type="Structure">
        <rotation type="Structure"><w type="Float">0.955336489125606</w><x type="Float">0</x><y type="Float">0</y><z type="Float">0.29552020666133955</z></rotation>
        <translation type="Structure"><x type="Float">10</x><y type="Float">-4</y><z type="Float">2</z></translation>
      </pose>
      <intensityLimits type="Structure"><intensityMinimum type="Integer">0</intensityMinimum><intensityMaximum type="Integer">8191</intensityMaximum></intensityLimits>
      <colorLimits type="Structure"><colorRedMinimum type="Integer">0</colorRedMinimum><colorRedMaximum type="Integer">255</colorRedMaximum><colorGreenMinimum type="Integer">0</colorGreenMinimum><colorGreenMaximum type="Integer">255</colorGreenMaximum><colorBlueMinimum type="Integer">0</colorBlueMinimum><colorBlueMaximum type="Integer">255</colorBlueMaximum></colorLimits>
      <cartesianBounds type="Structure"><xMinimum type="Float">-3.4318294525146484</xMinimum><xMaximum type="Float">3.4958417415618896</xMaximum><yMinimum type="Float">-3.2138447761535645</yMinimum><yMaximum type="Float">2.9260811805725098</yMaximum><zMinimum type="Float">0</zMinimum><zMaximum type="Float">2.9000000953674316</zMaximum></cartesianBounds>
      <points type="CompressedVector" fileOffset="48" recordCount="30">
        <prototype type="Structure">
          <cartesianX type="Float" precision="single"/>
          <cartesianY type="Float" precision="single"/>
          <cartesianZ type="Float" precision="single"/>
          <intensity type="Integer" minimum="0" maximum="8191"/>
          <colorRed type="Integer" minimum="0" maximum="255"/>
          <colorGreen type="Integer" minimum="0" maximum="255"/>
          <colorBlue type="Integer" minimum="0" maximum="255"/>
          <rowIndex type="Integer" minimum="0" maximum="5"/>
          <columnIndex type="Integer" minimum="0" maximum="4"/>
          <nor:normalX type="Float" precision="single"/>
          <nor:normalY type="Float" precision="single"/>
          <nor:normalZ type="Float" precision="single"/>
        </prototype>
        <codecs type="Vector" allowHeterogeneousChildren="1"/>
      </points>
    </vectorChild>
  </data3D>
  <images2D type="Vector" allowHeterogeneousChildren="1"/>
</e57Root>
