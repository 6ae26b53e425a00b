<?xml version="1.0" encoding="utf-8"?>
<!-- Written by hand from CVAT's "XML annotation format" 1.1, interpolation mode: what a
     CVAT video task with two polyline tracks and a box exports. -->
<annotations>
  <version>1.1</version>
  <meta>
    <task>
      <id>7</id>
      <name>trail</name>
      <size>120</size>
      <mode>interpolation</mode>
      <overlap>0</overlap>
      <bugtracker></bugtracker>
      <flipped>False</flipped>
      <created>2026-12-01 10:00:00.000000+00:00</created>
      <updated>2026-12-01 11:00:00.000000+00:00</updated>
      <start_frame>0</start_frame>
      <stop_frame>119</stop_frame>
      <frame_filter></frame_filter>
      <labels>
        <label><name>trail</name><attributes></attributes></label>
        <label><name>hiker</name><attributes></attributes></label>
      </labels>
      <segments><segment><id>7</id><start>0</start><stop>119</stop><url>http://localhost:8080/?id=7</url></segment></segments>
      <owner><username>alice</username><email>alice@example.org</email></owner>
      <original_size><width>1280</width><height>720</height></original_size>
    </task>
    <dumped>2026-12-01 11:05:00.000000+00:00</dumped>
  </meta>
  <track id="0" label="trail" source="manual">
    <polyline frame="0" outside="0" occluded="0" keyframe="1" points="640.00,719.00;650.50,500.25;660.00,300.00" z_order="0">
    </polyline>
    <polyline frame="1" outside="0" occluded="0" keyframe="0" points="641.00,719.00;651.50,500.25;661.00,300.00" z_order="0">
    </polyline>
    <polyline frame="2" outside="1" occluded="0" keyframe="1" points="641.00,719.00;651.50,500.25;661.00,300.00" z_order="0">
    </polyline>
  </track>
  <track id="1" label="trail" source="manual">
    <polyline frame="1" outside="0" occluded="0" keyframe="1" points="100,719;110,650;120,600;130,560;140,530;150,500;160,480;170,460;180,440;190,420;200,400;210,380" z_order="0">
    </polyline>
  </track>
  <track id="2" label="hiker" source="manual">
    <box frame="1" outside="0" occluded="0" keyframe="1" xtl="500.00" ytl="300.00" xbr="540.00" ybr="400.00" z_order="0">
    </box>
  </track>
</annotations>
