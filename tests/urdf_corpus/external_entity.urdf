<?xml version="1.0"?>
<!DOCTYPE robot [
  <!ENTITY secret SYSTEM "file:///etc/passwd">
]>
<robot name="xxe">
  <link name="base"/>
  <link name="&secret;"/>
</robot>
