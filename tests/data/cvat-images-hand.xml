<?xml version="1.0" encoding="utf-8"?>
<!-- Written by hand from CVAT's "XML annotation format" 1.1, annotation mode (images). -->
<annotations>
  <version>1.1</version>
  <meta>
    <task>
      <id>8</id>
      <name>stills</name>
      <size>3</size>
      <mode>annotation</mode>
      <overlap>0</overlap>
      <labels><label><name>trail</name><attributes></attributes></label></labels>
    </task>
  </meta>
  <image id="0" name="frame_000000.png" width="1280" height="720">
    <polyline label="trail" occluded="0" source="manual" points="600,719;620,500;640,300" z_order="0">
    </polyline>
    <polygon label="trail" occluded="0" source="manual" points="1,1;20,1;20,20" z_order="0">
    </polygon>
  </image>
  <image id="2" name="frame_000002.png" width="1280" height="720">
    <polyline label="trail" occluded="0" source="manual" points="610,719;630,500" z_order="0">
    </polyline>
    <polyline label="trail" occluded="0" source="manual" points="200,719;250,600;300,500" z_order="0">
    </polyline>
  </image>
</annotations>
