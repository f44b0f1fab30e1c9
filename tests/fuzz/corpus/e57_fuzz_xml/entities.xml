<?xml version="1.0"?>
<!-- c --><a x="&lt;&#65;&#x42;" y='q'><b><![CDATA[x]]y]]></b>&amp;<nor:c/></a>
