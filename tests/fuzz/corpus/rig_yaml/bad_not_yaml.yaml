<?xml version="1.0"?>
<opencv_storage>
</opencv_storage>
