<?xml version="1.0" encoding="UTF-8"?>
<e57Root type="Structure" xmlns="http://www.astm.org/COMMIT/E57/2010-e57-v1.0" xmlns:nor="http://www.libe57.org/E57_NOR_surface_normals.txt">
  <formatName type="String"><![CDATA[ASTM E57 3D Imaging Data File]]></formatName>
  <guid type="String"><![CDATA[{33AB0899-5AF8-733A-459F-1CD5917DEF72}]]></guid>
  <versionMajor type="Integer">1</versionMajor>
  <versionMinor type="Integer">0</versionMinor>
  <e57LibraryVersion type="String"><![CDATA[pointwall]]></e57LibraryVersion>
  <coordinateMetadata type="String"/>
  <data3D type="Vector" allowHeterogeneousChildren="1">
    <vectorChild type="Structure">
      <guid type="String"><![CDATA[{6CF8C55F-9210-39BF-4DF8-FF89654979E0}]]></guid>
      <name type="String">a</name>
      <pose type="Structure">
        <rotation type="Structure"><w type="Float">1</w><x type="Float">0</x><y type="Float">0</y><z type="Float">0</z></rotation>
        <translation type="Structure"><x type="Float">0</x><y type="Float">0</y><z type="Float">0</z></translation>
      </pose>
      <intensityLimits type="Structure"><intensityMinimum type="Integer">0</intensityMinimum><intensityMaximum type="Integer">65535</intensityMaximum></intensityLimits>
      <colorLimits type="Structure"><colorRedMinimum type="Integer">0</colorRedMinimum><colorRedMaximum type="Integer">65535</colorRedMaximum><colorGreenMinimum type="Integer">0</colorGreenMinimum><colorGreenMaximum type="Integer">65535</colorGreenMaximum><colorBlueMinimum type="Integer">0</colorBlueMinimum><colorBlueMaximum type="Integer">65535</colorBlueMaximum></colorLimits>
      <cartesianBounds type="Structure"><xMinimum type="Float">-3</xMinimum><xMaximum type="Float">2.9718</xMaximum><yMinimum type="Float">-1.8954000000000002</yMinimum><yMaximum type="Float">2</yMaximum><zMinimum type="Float">0</zMinimum><zMaximum type="Float">1.9000000000000001</zMaximum></cartesianBounds>
      <points type="CompressedVector" fileOffset="48" recordCount="20">
        <prototype type="Structure">
          <cartesianX type="ScaledInteger" minimum="-30000" maximum="29718" scale="1e-04" offset="0"/>
          <cartesianY type="ScaledInteger" minimum="-18954" maximum="20000" scale="1e-04" offset="0"/>
          <cartesianZ type="ScaledInteger" minimum="0" maximum="19000" scale="1e-04" offset="0"/>
          <intensity type="Integer" minimum="0" maximum="65535"/>
          <colorRed type="Integer" minimum="0" maximum="65535"/>
          <colorGreen type="Integer" minimum="0" maximum="65535"/>
          <colorBlue type="Integer" minimum="0" maximum="65535"/>
          <rowIndex type="Integer" minimum="0" maximum="3"/>
          <columnIndex type="Integer" minimum="0" maximum="4"/>
        </prototype>
        <codecs type="Vector" allowHeterogeneousChildren="1"/>
      </points>
    </vectorChild>
    <vectorChild type="Structure">
      <guid type="String"><![CDATA[{4665BDA8-A135-5016-73A3-3CDBD8D79F06}]]></guid>
      <name type="String">b</name>
      <pose type="Structure">
        <rotation type="Structure"><w type="Float">0.955336489125606</w><x type="Float">0</x><y type="Float">0</y><z type="Float">0.29552020666133955</z></rotation>
        <translation type="Structure"><x type="Float">10</x><y type="Float">-4</y><z type="Float">2</z></translation>
      </pose>
      <intensityLimits type="Structure"><intensityMinimum type="Integer">0</intensityMinimum><intensityMaximum type="Integer">65535</intensityMaximum></intensityLimits>
      <colorLimits type="Structure"><colorRedMinimum type="Integer">0</colorRedMinimum><colorRedMaximum type="Integer">65535</colorRedMaximum><colorGreenMinimum type="Integer">0</colorGreenMinimum><colorGreenMaximum type="Integer">65535</colorGreenMaximum><colorBlueMinimum type="Integer">0</colorBlueMinimum><colorBlueMaximum type="Integer">65535</colorBlueMaximum></colorLimits>
      <cartesianBounds type="Structure"><xMinimum type="Float">-3.4318</xMinimum><xMaximum type="Float">3.3255000000000003</xMaximum><yMinimum type="Float">-1.2597</yMinimum><yMaximum type="Float">2.166</yMaximum><zMinimum type="Float">0</zMinimum><zMaximum type="Float">1.1</zMaximum></cartesianBounds>
      <points type="CompressedVector" fileOffset="428" recordCount="12">
        <prototype type="Structure">
          <cartesianX type="ScaledInteger" minimum="-34318" maximum="33255" scale="1e-04" offset="0"/>
          <cartesianY type="ScaledInteger" minimum="-12597" maximum="21660" scale="1e-04" offset="0"/>
          <cartesianZ type="ScaledInteger" minimum="0" maximum="11000" scale="1e-04" offset="0"/>
          <intensity type="Integer" minimum="0" maximum="65535"/>
          <colorRed type="Integer" minimum="0" maximum="65535"/>
          <colorGreen type="Integer" minimum="0" maximum="65535"/>
          <colorBlue type="Integer" minimum="0" maximum="65535"/>
          <rowIndex type="Integer" minimum="0" maximum="2"/>
          <columnIndex type="Integer" minimum="0" maximum="4"/>
        </prototype>
        <codecs type="Vector" allowHeterogeneousChildren="1"/>
      </points>
    </vectorChild>
  </data3D>
  <images2D type="Vector" allowHeterogeneousChildren="1"/>
</e57Root>
